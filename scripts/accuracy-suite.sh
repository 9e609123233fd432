#!/usr/bin/env bash
# The fixed accuracy suite (docs/accuracy.md): corrupts the benchmark takes with fixed seeds, runs every
# method of `kinrepair eval` on them and writes the tables into docs/accuracy.md between the
# "accuracy-suite" markers. The tables carry no timings, so a rerun rewrites the file bit for bit.
#
#   scripts/accuracy-suite.sh            # builds ./build (Release) if needed, data from ../shared/data
#   KINREPAIR_DATA_DIR=/data KINREPAIR_BUILD_DIR=build-x scripts/accuracy-suite.sh
#   scripts/accuracy-suite.sh --check    # exit 1 when docs/accuracy.md would change (nothing written)
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
# shellcheck source=lib/splice-tables.sh
. "$ROOT/scripts/lib/splice-tables.sh"
DATA="${KINREPAIR_DATA_DIR:-$ROOT/../shared/data}"
BUILD="${KINREPAIR_BUILD_DIR:-build}"
THREADS="${KINREPAIR_THREADS:-2}"
DOC=docs/accuracy.md
CHECK=0
[ "${1:-}" = "--check" ] && CHECK=1

T="$DATA/takes"
for f in "$T/cmu-135_02/135_02.c3d" "$T/hdm05-dg/HDM_dg_06-03_03_120.c3d" "$T/cmu-01_01/01_01.c3d"; do
  [ -f "$f" ] || { echo "accuracy-suite: $f not found (set KINREPAIR_DATA_DIR)" >&2; exit 1; }
done

start=$(date +%s.%N)
if [ ! -f "$BUILD/build.ninja" ] && [ ! -f "$BUILD/Makefile" ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$BUILD" --target kinrepair-cli -j2 >/dev/null
K="$BUILD/kinrepair"

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

# Subjects: 135_02 and HDM05 dg from their Vicon solves, 01_01 from its markers alone (cmu41 template).
"$K" calibrate --markers "$T/cmu-135_02/135_02.c3d" --motion "$T/cmu-135_02/135_02.amc" \
  --skeleton "$T/cmu-135_02/135.asf" -o "$WORK/135.json" >/dev/null
"$K" calibrate --markers "$T/hdm05-dg/HDM_dg_06-03_03_120.c3d" --motion "$T/hdm05-dg/HDM_dg_06-03_03_120.amc" \
  --skeleton "$T/hdm05-dg/HDM_dg.asf" -o "$WORK/dg.json" >/dev/null 2>&1
"$K" calibrate --markers "$T/cmu-01_01/01_01.c3d" --template cmu41 -o "$WORK/01.json" >/dev/null 2>&1
"$K" calibrate --markers "$T/cmu-135_02/135_02.c3d" --template cmu41 -o "$WORK/135-cmu41.json" >/dev/null 2>&1
# A take of another marker set made by skinning one onto a CMU motion (ground truth without soft tissue).
"$K" synth -q --template cluster-lower --motion "$DATA/motions/cmu/131/131_02.amc" \
  --skeleton "$DATA/motions/cmu/131/131.asf" --frames 100000 -o "$WORK/clusters-131_02.c3d"

# Every method but the neural ones, whose shipped model knows the cmu41 markers only.
NOT_NEURAL=original,ordinary-solve,linear,spline,quintic,pattern,rigid,pca,polynomial,local,reference-robust,kinematic-robust,kinematic-robust-quintic
Q="$DATA/c3d/c3dorg-sample26"
# name | take | subject (a file, or "auto": the automatic subject of the clean take) | profile | seeds | extra | methods
SUITE=(
  "cmu-135_02|$T/cmu-135_02/135_02.c3d|$WORK/135.json|default|1-2|--patterns $DATA|all"
  "hdm05-dg|$T/hdm05-dg/HDM_dg_06-03_03_120.c3d|$WORK/dg.json|default|1-5|--patterns $DATA|all"
  "cmu-01_01|$T/cmu-01_01/01_01.c3d|$WORK/01.json|gaps|1-2||all"
  "cmu-135_02, cmu41 calibrated from its markers|$T/cmu-135_02/135_02.c3d|$WORK/135-cmu41.json|default|1-2||kinematic-robust"
  "cmu-135_02, automatic subject|$T/cmu-135_02/135_02.c3d|auto|default|1-2||kinematic-robust"
  "cmu-01_01, automatic subject|$T/cmu-01_01/01_01.c3d|auto|gaps|1-2||kinematic-robust"
  "qualisys-walking-1 (Walking_Hybrid_1_1)|$Q/Walking_Hybrid_1_1.c3d|auto|default|1-3||$NOT_NEURAL"
  "qualisys-walking-2 (Walking_Hybrid_1_2)|$Q/Walking_Hybrid_1_2.c3d|auto|default|1-3||$NOT_NEURAL"
  "qualisys-walking-3 (Walking_Hybrid_1_3)|$Q/Walking_Hybrid_1_3.c3d|auto|default|1-3||$NOT_NEURAL"
  "qualisys-standing (Standing_Hybrid_1)|$Q/Standing_Hybrid_1.c3d|auto|default|1-3||$NOT_NEURAL"
  "plug-in-gait (PiG_Motion-FlatFoot-Full)|$DATA/c3d/btk/PiG/PiG_Motion-FlatFoot-Full.c3d|auto|default|1-3||$NOT_NEURAL"
  "clusters on CMU 131_02 (made)|$WORK/clusters-131_02.c3d|auto|default|1-3||$NOT_NEURAL"
)

OUT="$WORK/tables.md"
: >"$OUT"
for entry in "${SUITE[@]}"; do
  IFS='|' read -r name take subject profile seeds extra methods <<<"$entry"
  file=$(printf '%s' "$name" | tr -c 'A-Za-z0-9_.-' '_')
  if [ "$subject" = auto ]; then subject_args=(--auto-subject); else subject_args=(--subject "$subject"); fi
  t0=$(date +%s.%N)
  # shellcheck disable=SC2086
  "$K" eval -q --clean "$take" "${subject_args[@]}" --methods "$methods" --seeds "$seeds" --profile "$profile" \
    --threads "$THREADS" $extra --markdown "$WORK/$file.md" --json "$WORK/$file.scores.json" >"$WORK/$file.txt"
  t1=$(date +%s.%N)
  printf '%s: %.1f s\n' "$name" "$(echo "$t1 - $t0" | bc)"
  cat "$WORK/$file.txt"
  patterns="parametric gaps only"
  [ -n "$extra" ] && patterns="with real gap patterns"
  {
    echo "### $name — profile \`$profile\`, seeds $seeds, $patterns"
    echo
    head -n 1 "$WORK/$file.txt" | sed -e "s|^[^:]*: ||" -e "s|$WORK/||" -e 's/^/Take: /'
    if [ "$subject" = auto ]; then echo; echo 'Subject: the automatic subject of the clean take (`eval --auto-subject`).'; fi
    echo
    cat "$WORK/$file.md"
    echo
  } >>"$OUT"
done

# Clean takes: each suite take repaired as it is (profile none), with its subject: what the repair changes
# where nothing was broken. One line per take (the same take with several subjects once per subject).
{
  echo "### Clean takes: what the repair changes where nothing was broken"
  echo
  echo "Each take repaired uncorrupted (\`eval --profile none --methods kinematic-robust\`) with the subject of"
  echo "its row above: the valid samples, and those the repair moved by more than 5 mm."
  echo
  echo "| take (subject) | valid samples | moved > 5 mm | their mean move (mm) |"
  echo "|---|---:|---:|---:|"
} >>"$OUT"
for entry in "${SUITE[@]}"; do
  IFS='|' read -r name take subject profile seeds extra methods <<<"$entry"
  if [ "$subject" = auto ]; then subject_args=(--auto-subject); else subject_args=(--subject "$subject"); fi
  "$K" eval -q --clean "$take" "${subject_args[@]}" --methods kinematic-robust --seeds 1 --profile none \
    --threads "$THREADS" --json "$WORK/clean.json" >/dev/null
  # From the scores JSON (one row): valid clean samples, percent moved, their mean move.
  field() { grep -o "\"$1\": *[-0-9.e+]*\|\"$1\": *null" "$WORK/clean.json" | head -n 1 | sed 's/.*: *//'; }
  samples=$(field clean_samples) moved=$(field clean_moved) pct=$(field clean_moved_pct) mean=$(field clean_moved_mean_mm)
  if [ "$mean" = null ]; then mean="–"; else mean=$(printf '%.1f' "$mean"); fi
  printf '| %s | %s | %s (%.3f %%) | %s |\n' "$name" "$samples" "$moved" "$pct" "$mean" >>"$OUT"
done
echo >>"$OUT"

# Splice the tables between the markers.
total=$(echo "$(date +%s.%N) - $start" | bc)
splice_tables accuracy-suite "$DOC" "$OUT" "$WORK" "$CHECK"
printf 'accuracy suite: %.0f s in all\n' "$total"
