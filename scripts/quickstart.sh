#!/usr/bin/env bash
# Sets up kinrepair and runs its main job on the built-in default take.
# Today (foundation stage): writes the procedural walker take (made by kinrepair itself, with
# occlusion gaps) to out/walker.c3d and prints what it holds with `kinrepair info`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
mkdir -p out
build/kinrepair synth -o out/walker.c3d --frames 2400 --seed 1
build/kinrepair info out/walker.c3d
