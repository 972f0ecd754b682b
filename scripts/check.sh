#!/usr/bin/env bash
# The quality gates and the tests, as the README's test command runs them (and .ci/run).
# Each gate prints what it found; the first that fails stops the run with its exit code.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=.venv/bin
echo "== ruff check"
"$bin/ruff" check crane_dynamics test bench examples scripts launch setup.py
echo "== ruff format --check"
"$bin/ruff" format --check crane_dynamics test bench examples scripts launch setup.py
echo "== mypy"
if [ -n "${CRANE_MYPY_SKIP_MODEL:-}" ]; then
  # CRANE_MYPY_SKIP_MODEL set: type-check everything but the model, whose modules are then
  # read for their types without being checked (for a branch whose model is not typed yet).
  "$bin/mypy" --follow-imports=silent \
      $(find crane_dynamics -name '*.py' -not -path 'crane_dynamics/model/*' | sort) \
      crane_dynamics/model/yaml_source.py
else
  "$bin/mypy" crane_dynamics
fi
echo "== lint-imports"
"$bin/lint-imports" --no-cache
echo "== pytest"
set +e
"$bin/python" -m pytest -q "$@"
code=$?
set -e
if [ "$code" -eq 5 ]; then
  echo "pytest collected no test: failing" >&2
  exit 1
fi
exit "$code"
