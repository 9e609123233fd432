#!/usr/bin/env bash
# Sets up and runs every test of kinrepair; this is the README's test command and what CI runs.
#   1. Release build + the GoogleTest suite (ctest), real-data tests read ../shared/data;
#   2. the same suite built with AddressSanitizer + UndefinedBehaviorSanitizer (clang);
#   3. each libFuzzer target for a short while (FUZZ_SECONDS, default 20) on seeds from the data.
# Usage: scripts/test.sh [--quick]   (--quick runs step 1 only)
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
data_dir="${KINREPAIR_DATA_DIR:-$root/../shared/data}"
jobs=$(nproc)

quick=0
[[ "${1:-}" == "--quick" ]] && quick=1

if ((quick)); then scripts/install-deps.sh; else scripts/install-deps.sh --fuzz; fi

# The Python module and its pytest suite are built for the first python3 that has numpy and pytest (Debian's
# python3-numpy, python3-pytest): a python3 earlier on PATH without them (pyenv's, a virtual environment)
# would otherwise get the module and skip its tests.
python_args=()
for py in python3 /usr/bin/python3; do
  if command -v "$py" >/dev/null && "$py" -c "import numpy, pytest" 2>/dev/null; then
    python_args=(-DPython3_EXECUTABLE="$(command -v "$py")")
    break
  fi
done

echo "== 1/3 release build and tests"
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_TESTS=ON -DKINREPAIR_BUILD_BENCH=ON \
  -DKINREPAIR_DATA_DIR="$data_dir" "${python_args[@]}" >/dev/null
cmake --build build -j"$jobs"
ctest --test-dir build --output-on-failure -j"$jobs"
((quick)) && exit 0

echo "== 2/3 sanitizer build (ASan + UBSan) and tests"
# -O1 and line tables only (not full debug info): the sanitizers' reports keep file:line stacks,
# and the build, the longest step of CI, is about a fifth shorter than at RelWithDebInfo's -O2 -g.
CC=clang CXX=clang++ cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
  -DKINREPAIR_SANITIZE=ON -DKINREPAIR_BUILD_FUZZERS=ON -DKINREPAIR_BUILD_TESTS=ON -DKINREPAIR_BUILD_BENCH=OFF \
  -DKINREPAIR_UNITY_LIBRARY=ON -DKINREPAIR_DATA_DIR="$data_dir" >/dev/null
cmake --build build-asan -j"$jobs"
# The whole-take numeric tests (calibration and solves of real 5000-frame takes) run ~30x slower
# under the sanitizers and add no parser coverage; they ran in step 1, and the solver and
# calibration code is exercised here by their synthetic tests. Convention for new tests: a suite
# whose name ends in "Slow" (e.g. FillSlow, RepairSlow) runs whole real takes and is skipped here.
# Three CLI tests run whole repairs of real takes (40-53 s each here) to check what the CLI says and
# writes, which the release run checks; their repair code runs here in the repair's own tests.
heavy='^(CalibrateReal|CliCalibrate|CliSolve)[.]|^SolveTake[.]RobustColdStart|^CalibFromMarkers[.]RealTake|^[A-Za-z0-9_]*Slow[.]'
heavy+='|^CliRoles[.]RepairChangesMarkersOnly$|^CliBadInput[.]InventedTracksAreReportedAndRefusedOnRequest$'
heavy+='|^CliEval[.]BadArgumentsAreClearErrors$'
# Likewise tests of what the CLI prints (progress, --quiet, --verbose: 17-32 s each here) and the batch
# cases whose time is their child repairs (the batch's own code runs here in its other cases).
heavy+='|^CliOutput[.](QuietLeavesStderrEmpty|VerboseEvalListsEveryRun|VerboseShowsStageTimings)$'
heavy+='|^ProgressHooks[.]EvaluateCountsSeedsTimesMethods$'
heavy+='|^CliBatch[.](redo_what_changed|gltf|slurm_scripts|index_sorts_in_chromium)$'
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j"$jobs" -E "$heavy"

echo "== 3/3 fuzzing (${FUZZ_SECONDS:-20} s per target)"
scripts/fuzz.sh build-asan "${FUZZ_SECONDS:-20}" "$data_dir"
