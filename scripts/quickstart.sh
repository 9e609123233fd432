#!/usr/bin/env bash
# Sets up kinrepair and runs its main job on a built-in default: `kinrepair demo` makes a take with
# the project's own code (the cmu41 subject walking), corrupts it the way real sessions break,
# repairs it, writes the repaired C3D, BVH and HTML report to out/demo/, and prints the accuracy
# against the truth it knows. Installs and builds only what that needs: the library and the CLI
# (no tests, benchmarks or browser test: scripts/test.sh sets those up).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh --demo
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_TESTS=OFF -DKINREPAIR_BUILD_BENCH=OFF \
  "$@" >/dev/null
cmake --build build --target kinrepair-cli -j"$(nproc)"
build/kinrepair demo --out-dir out/demo
