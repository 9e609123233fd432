#!/bin/sh
# Converts CMU 135_02 (AMC + ASF) to BVH with kinrepair and imports it with Blender's BVH importer in
# background mode; checks the armature has every joint as a bone and the action every frame.
# Usage: bvh_import_test.sh KINREPAIR DATA_DIR WORK_DIR   (exit 77: skipped)
set -eu
cli=$1 data=$2 work=$3
blender=${KINREPAIR_BLENDER:-blender}
if ! command -v "$blender" >/dev/null 2>&1; then
  echo "skipped: blender not found (apt-get install --no-install-recommends blender)"
  exit 77
fi
take="$data/takes/cmu-135_02"
[ -f "$take/135_02.amc" ] || { echo "skipped: $take/135_02.amc not found"; exit 77; }
rm -rf "$work" && mkdir -p "$work"
"$cli" convert "$take/135_02.amc" "$work/135_02.bvh" --skeleton "$take/135.asf" -q
joints=$(grep -cE '^\s*(ROOT|JOINT) ' "$work/135_02.bvh")
frames=$(sed -n 's/^Frames:[[:space:]]*//p' "$work/135_02.bvh")
out=$("$blender" -b --factory-startup --python "$(dirname "$0")/import_bvh.py" -- "$work/135_02.bvh" 2>&1 || true)
line=$(printf '%s\n' "$out" | grep '^IMPORTED ' || true)
if [ -z "$line" ]; then
  printf '%s\n' "$out" | tail -n 30
  echo "FAIL: Blender did not import $work/135_02.bvh"
  exit 1
fi
echo "$line (the file: $joints joints, $frames frames)"
set -- $line
[ "$2" = "$joints" ] || { echo "FAIL: $2 bones, the file has $joints joints"; exit 1; }
[ "$3" = "$frames" ] || { echo "FAIL: the action spans $3 frames, the file has $frames"; exit 1; }
echo ok
