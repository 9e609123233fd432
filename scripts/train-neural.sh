#!/usr/bin/env bash
# Trains the shipped neural model models/cmu41.krnn (docs/neural.md) with the exact settings used:
#   scripts/train-neural.sh                 # CPU, 2 threads: 10-50 min as the 2-core machine's load varies
#   MAX_STEPS=500 OUT=/tmp/m.krnn scripts/train-neural.sh   # a quick try
# The run is limited by steps, not by time, so that a rerun does the same work on any machine: with the
# same thread count it reproduces the log's losses to the printed digits (docs/neural.md).
# Installs libtorch-dev with apt-get when missing, configures a build with -DKINREPAIR_BUILD_TRAINER=ON,
# builds kinrepair and kinrepair-train, calibrates the two subjects whose marker placements give the
# offset spread (their motion is not used), and trains.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
BUILD=${BUILD:-build-neural}
DATA=${DATA:-../shared/data}
OUT=${OUT:-models/cmu41.krnn}
MAX_STEPS=${MAX_STEPS:-18750}
MAX_MINUTES=${MAX_MINUTES:-600}
WIDTH=${WIDTH:-256}
BLOCKS=${BLOCKS:-3}
THREADS=${THREADS:-2}
EXTRA=${EXTRA:-}

if [ ! -f /usr/lib/x86_64-linux-gnu/cmake/Torch/TorchConfig.cmake ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update && $SUDO apt-get install -y libtorch-dev
fi
LAUNCHER=""; command -v ccache >/dev/null && LAUNCHER=-DCMAKE_CXX_COMPILER_LAUNCHER=ccache
cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_TRAINER=ON $LAUNCHER
cmake --build "$BUILD" -j"$THREADS" --target kinrepair-cli kinrepair-train

# Calibrated subjects for the placement spread (markers vs. the cmu41 template's placement).
SUBJ="$BUILD/neural-subjects"
mkdir -p "$SUBJ"
"$BUILD/kinrepair" calibrate --markers "$DATA/takes/hdm05-dg/HDM_dg_06-03_03_120.c3d" \
  --motion "$DATA/takes/hdm05-dg/HDM_dg_06-03_03_120.amc" --skeleton "$DATA/takes/hdm05-dg/HDM_dg.asf" \
  -o "$SUBJ/hdm05-dg.json"
"$BUILD/kinrepair" calibrate --markers "$DATA/takes/cmu-01_01/01_01.c3d" --template cmu41 -o "$SUBJ/cmu-01.json"

nice -n 10 "$BUILD/tools/train/kinrepair-train" --data "$DATA" -o "$OUT" \
  --placement-subject "$SUBJ/hdm05-dg.json" --placement-subject "$SUBJ/cmu-01.json" \
  --width "$WIDTH" --blocks "$BLOCKS" --batch 256 --lr 1e-3 --seed 1 --threads "$THREADS" \
  --max-steps "$MAX_STEPS" --max-minutes "$MAX_MINUTES" $EXTRA
