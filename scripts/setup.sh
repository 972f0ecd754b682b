#!/usr/bin/env bash
# Create (or update) the project's venv in .venv with everything it needs, and install the
# package into it in editable mode. Safe to run again; prints one line when done.
set -euo pipefail
cd "$(dirname "$0")/.."
python_bin="${PYTHON:-python3.11}"
command -v "$python_bin" >/dev/null || python_bin=python3
if [ ! -x .venv/bin/python ]; then
  "$python_bin" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
echo "crane_dynamics: venv ready in .venv"
