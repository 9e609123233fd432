#!/bin/sh
# Runs the module's pytest suite: run_pytest.sh PYTHON TESTS_DIR WORK_DIR (CTest PythonSlow.Pytest).
# Exit 77 (skipped) when that Python lacks pytest or numpy (scripts/install-deps.sh installs both).
python=$1 tests=$2 work=$3
if ! "$python" -c "import pytest, numpy" 2>/dev/null; then
  echo "$python has no pytest or numpy (python3-pytest, python3-numpy): Python tests skipped"
  exit 77
fi
mkdir -p "$work" && cd "$work" || exit 1
exec "$python" -m pytest -q -p no:cacheprovider "$tests"
