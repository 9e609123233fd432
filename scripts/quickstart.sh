#!/usr/bin/env bash
# Sets up kinrepair and runs its main job on a built-in default: `kinrepair demo` makes a take with
# the project's own code (the cmu41 subject walking), corrupts it the way real sessions break,
# repairs it, writes the repaired C3D, BVH and HTML report to out/demo/, and prints the accuracy
# against the truth it knows.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
build/kinrepair demo --out-dir out/demo
