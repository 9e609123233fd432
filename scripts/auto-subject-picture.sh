#!/usr/bin/env bash
# Makes docs/images/auto-subject.png: the skeleton that the automatic subject finds (docs/auto-subject.md)
# in two real takes, as the HTML report's 3D player draws it after a repair with it: Qualisys
# Walking_Hybrid_1_1 (thigh and shank clusters) and CMU 01_01 (41 Vicon markers).
#   scripts/auto-subject-picture.sh [BUILD_DIR] [DATA_DIR]   (defaults: build, ../shared/data)
# Needs the built CLI, Debian's chromium and web/node_modules (cd web && npm ci), as tests/browser does.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
data=${2:-${KINREPAIR_DATA_DIR:-../shared/data}}
cli="$build/kinrepair"
[[ -x "$cli" ]] || { echo "no $cli: build the CLI first (cmake --build $build --target kinrepair-cli)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

shot() {  # take name: the segment table, then the repair with the automatic subject and its report
  local take=$1 name=$2
  "$cli" calibrate --markers "$take" --auto -o "$work/$name.json" | tee "$work/$name.txt"
  "$cli" repair "$take" --auto-subject -o "$work/$name.c3d" --report "$work/$name.html"
}
# "7 segments, 25 markers" from the table's first line and the layout.
counts() {
  local segments markers
  segments=$(sed -n '1s/^automatic subject: \([0-9]*\) segments.*/\1/p' "$work/$1.txt")
  markers=$(grep -c '"label"' "$work/$1.json")
  echo "$segments segments, $markers markers"
}
shot "$data/c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d" wh
shot "$data/takes/cmu-01_01/01_01.c3d" cmu

# Mid-walk frames, zoomed in by 6 and 8 wheel steps from the player's start view, not turned.
node scripts/auto-subject-picture.mjs docs/images/auto-subject.png \
  "$work/wh.html|336|6|0|Qualisys Walking_Hybrid_1_1: $(counts wh)" \
  "$work/cmu.html|1200|8|0|CMU 01_01: $(counts cmu)"
