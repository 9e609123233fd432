#!/usr/bin/env bash
# Installs what is missing and builds everything of kinrepair (Release: library, CLI, tests,
# benchmarks) into build/. The quick start (scripts/quickstart.sh) builds only the CLI.
# Usage: scripts/build.sh [extra cmake args...]
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_TESTS=ON -DKINREPAIR_BUILD_BENCH=ON \
  "$@" >/dev/null
cmake --build build -j"$(nproc)"
