#!/bin/sh
# Blender's own importers on what kinrepair writes: every .glb and BVH of tests/gltf/make_cases.sh
# (convert of AMC and BVH; solves and a repair with the CMU template, the HDM05 skeleton and the
# automatic subject) imported by Blender in background mode, and every joint's place at three frames
# compared with the project's forward kinematics of the same motion: at most 0.1 mm apart.
# Usage: joints_test.sh KINREPAIR GLTF_EXPECTED DATA_DIR WORK_DIR   (exit 77: skipped)
set -eu
cli=$1 expected=$2 data=$3 work=$4
here=$(cd "$(dirname "$0")" && pwd)
blender=${KINREPAIR_BLENDER:-blender}
if ! command -v "$blender" >/dev/null 2>&1; then
  echo "skipped: blender not found (apt-get install --no-install-recommends blender)"
  exit 77
fi
rc=0
sh "$here/../gltf/make_cases.sh" "$cli" "$expected" "$data" "$work" || rc=$?
[ "$rc" -eq 0 ] || exit "$rc"
cd "$work"
failed=0
check() {  # KIND FILE EXPECTED
  out=$("$blender" -b --factory-startup --python "$here/check_joints.py" -- "$1" "$2" "$3" 2>&1 || true)
  line=$(printf '%s\n' "$out" | grep -E '^(JOINTS|MISSING) ' || true)
  set -- "$1" "$2" "$3" $line
  if [ "${4:-}" != JOINTS ]; then
    printf '%s\n' "$out" | tail -n 20
    echo "FAIL: Blender did not import $2 ${line:-}"
    failed=1
  elif awk "BEGIN { exit !($6 <= 1e-4) }"; then
    echo "ok   $2: $5 joint positions within $6 m of forward kinematics"
  else
    echo "FAIL $2: a joint is $6 m from forward kinematics (over 0.1 mm)"
    failed=1
  fi
}
while read -r name glb exp bvh bexp; do
  check glb "$glb" "$exp"
  [ -n "${bvh:-}" ] && check bvh "$bvh" "$bexp"
done <cases.txt
exit "$failed"
