#!/bin/sh
# Makes the glTF viewer tests' cases with the real CLI: for each, NAME.glb and NAME.expected.json (where
# the joints must be, from gltf_expected), and for the solves NAME.bvh (the BVH of the same solve, for
# Blender's BVH importer) and NAME.bvh-expected.json (its joints in its own units and axes). Lists them in
# WORK/cases.txt as "NAME GLB EXPECTED [BVH BVH_EXPECTED]".
# Usage: make_cases.sh KINREPAIR GLTF_EXPECTED DATA_DIR WORK_DIR   (exit 77: no data)
set -eu
cli=$1 expected=$2 data=$3 work=$4
t135="$data/takes/cmu-135_02" t01="$data/takes/cmu-01_01" thdm="$data/takes/hdm05-dg"
walk="$data/c3d/c3dorg-sample26/Walking_Hybrid_1_1.c3d"
for f in "$t135/135_02.amc" "$t01/01_01.c3d" "$t01/01_01.bvh" "$thdm/HDM_dg_06-03_03_120.c3d" "$walk"; do
  [ -f "$f" ] || { echo "skipped: $f not found"; exit 77; }
done
rm -rf "$work" && mkdir -p "$work" && cd "$work"
: >cases.txt
frames=0,100,-1

# 1. CMU 135_02 as AMC + ASF, converted (Y-up, ASF units carry metres).
"$cli" convert "$t135/135_02.amc" amc-135_02.glb --skeleton "$t135/135.asf" -q
"$expected" amc-135_02.expected.json --frames $frames --asf "$t135/135.asf" --amc "$t135/135_02.amc"
echo "amc-135_02 amc-135_02.glb amc-135_02.expected.json" >>cases.txt

# 2. CMU's own BVH of 01_01, converted with its unit guessed (CMU ASF units).
"$cli" convert "$t01/01_01.bvh" bvh-01_01.glb -q
"$expected" bvh-01_01.expected.json --frames $frames --bvh "$t01/01_01.bvh" --bvh-unit 0.05644444444444444
echo "bvh-01_01 bvh-01_01.glb bvh-01_01.expected.json" >>cases.txt

# A solve or repair of a take with a subject: the .glb (in the lab, Z-up, with markers) and the BVH of the
# same motion, whose forward kinematics placed by the subject is where the joints must be.
solved() {  # NAME SUBJECT
  "$expected" "$1.expected.json" --frames $frames --bvh "$1.bvh" --subject "$2"
  "$expected" "$1.bvh-expected.json" --frames $frames --bvh "$1.bvh" --subject "$2" --skeleton-space 1
  echo "$1 $1.glb $1.expected.json $1.bvh $1.bvh-expected.json" >>cases.txt
}
# 3. CMU 01_01 with the cmu41 template calibrated to it, solved.
"$cli" calibrate --markers "$t01/01_01.c3d" --template cmu41 -o cmu41-01_01.json -q >/dev/null
"$cli" solve "$t01/01_01.c3d" --subject cmu41-01_01.json -o solve-cmu41-01_01.bvh --gltf solve-cmu41-01_01.glb -q >/dev/null
solved solve-cmu41-01_01 cmu41-01_01.json
# 4. HDM05 with its own skeleton (calibrated from its AMC), solved.
"$cli" calibrate --markers "$thdm/HDM_dg_06-03_03_120.c3d" --motion "$thdm/HDM_dg_06-03_03_120.amc" \
  --skeleton "$thdm/HDM_dg.asf" -o hdm05.json -q >/dev/null
"$cli" solve "$thdm/HDM_dg_06-03_03_120.c3d" --subject hdm05.json -o solve-hdm05.bvh --gltf solve-hdm05.glb -q >/dev/null
solved solve-hdm05 hdm05.json
# 5. A Qualisys lower-body take with the automatic subject, repaired.
"$cli" calibrate --markers "$walk" --auto -o auto-walking.json -q >/dev/null
"$cli" repair "$walk" --subject auto-walking.json -o repair-auto-walking.c3d --bvh repair-auto-walking.bvh \
  --gltf repair-auto-walking.glb -q >/dev/null
solved repair-auto-walking auto-walking.json
