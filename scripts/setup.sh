#!/usr/bin/env bash
# Create (or update) the project's venv in .venv with everything it needs, install the package
# into it in editable mode, and compile the model's kernels into the user's cache
# (`crane-dynamics compile`), so that no first run sits through numba's compilation; prints
# the time the compilation added (a few seconds when the kernels are already cached). Safe to
# run again; CRANE_SKIP_COMPILE=1 skips the compilation.
set -euo pipefail
cd "$(dirname "$0")/.."
python_bin="${PYTHON:-python3.11}"
command -v "$python_bin" >/dev/null || python_bin=python3
if [ ! -x .venv/bin/python ]; then
  "$python_bin" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-deps -e .
if [ "${CRANE_SKIP_COMPILE:-0}" != "1" ]; then
  started=$(date +%s.%N)
  .venv/bin/crane-dynamics compile
  ended=$(date +%s.%N)
  awk -v a="$started" -v b="$ended" \
    'BEGIN { printf "crane_dynamics: compiling the kernels added %.1f s to the setup\n", b - a }'
fi
echo "crane_dynamics: venv ready in .venv"
