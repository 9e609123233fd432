#!/usr/bin/env bash
# Gaps against the published fillers (docs/accuracy.md): repairs each broken take of the peers' folder
# (../shared/peers/suite-gaps, README there) with `kinrepair repair`, scores it and the published
# methods' files of the same take with `kinrepair score`, pooled over the take's seeds, and writes one
# table per take into docs/accuracy.md between the "peers-suite" markers. No timings: a rerun rewrites
# the file bit for bit.
#
#   scripts/peers-suite.sh              # builds ./build (Release) if needed; data ../shared/data, peers ../shared/peers
#   KINREPAIR_PEERS_DIR=/peers KINREPAIR_DATA_DIR=/data KINREPAIR_BUILD_DIR=build-x scripts/peers-suite.sh
#   scripts/peers-suite.sh --check      # exit 1 when docs/accuracy.md would change (nothing written)
#   scripts/peers-suite.sh --per-seed   # also print every seed's figures (not written to the docs)
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
# shellcheck source=lib/splice-tables.sh
. "$ROOT/scripts/lib/splice-tables.sh"
DATA="${KINREPAIR_DATA_DIR:-$ROOT/../shared/data}"
PEERS="${KINREPAIR_PEERS_DIR:-$ROOT/../shared/peers}"
BUILD="${KINREPAIR_BUILD_DIR:-build}"
THREADS="${KINREPAIR_THREADS:-2}"
DOC=docs/accuracy.md
CHECK=0 PER_SEED=0
for arg in "$@"; do
  case "$arg" in
    --check) CHECK=1 ;;
    --per-seed) PER_SEED=1 ;;
    *) echo "peers-suite: unknown argument $arg (--check, --per-seed)" >&2; exit 2 ;;
  esac
done

P="$PEERS/suite-gaps"
T="$DATA/takes"
# take | clean take | seeds
SUITE=(
  "cmu-135_02|$T/cmu-135_02/135_02.c3d|1 2"
  "cmu-01_01|$T/cmu-01_01/01_01.c3d|1 2"
  "hdm05-dg|$T/hdm05-dg/HDM_dg_06-03_03_120.c3d|1 2 3 4 5"
)
# The published methods' files: row name | file suffix.
PEER_ROWS=("mcrecovery|mcrecovery" "PredictMissingMarkers|predictmissingmarkers")

# Every input first: a missing peers folder is an error, never a silent skip.
[ -d "$P" ] || { echo "peers-suite: $P not found (the published fillers' outputs; set KINREPAIR_PEERS_DIR)" >&2; exit 1; }
for entry in "${SUITE[@]}"; do
  IFS='|' read -r name clean seeds <<<"$entry"
  [ -f "$clean" ] || { echo "peers-suite: $clean not found (set KINREPAIR_DATA_DIR)" >&2; exit 1; }
  for s in $seeds; do
    for suffix in broken.c3d truth.json mcrecovery.c3d predictmissingmarkers.c3d; do
      [ -f "$P/$name.s$s.$suffix" ] || { echo "peers-suite: $P/$name.s$s.$suffix not found" >&2; exit 1; }
    done
  done
done

start=$(date +%s.%N)
if [ ! -f "$BUILD/build.ninja" ] && [ ! -f "$BUILD/Makefile" ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DKINREPAIR_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$BUILD" --target kinrepair-cli -j2 >/dev/null
K="$BUILD/kinrepair"

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

# Subjects as in the peers' README and scripts/accuracy-suite.sh: 135_02 and HDM05 dg from their Vicon
# solves, 01_01 from its markers alone (cmu41 template).
"$K" calibrate -q --markers "$T/cmu-135_02/135_02.c3d" --motion "$T/cmu-135_02/135_02.amc" \
  --skeleton "$T/cmu-135_02/135.asf" -o "$WORK/cmu-135_02.json" >/dev/null
"$K" calibrate -q --markers "$T/hdm05-dg/HDM_dg_06-03_03_120.c3d" --motion "$T/hdm05-dg/HDM_dg_06-03_03_120.amc" \
  --skeleton "$T/hdm05-dg/HDM_dg.asf" -o "$WORK/hdm05-dg.json" >/dev/null
"$K" calibrate -q --markers "$T/cmu-01_01/01_01.c3d" --template cmu41 -o "$WORK/cmu-01_01.json" >/dev/null

# One table per take from the scores JSON of `kinrepair score`: Δpos (cm) overall and per gap bucket,
# the unrepaired samples in brackets, and the clean samples moved by more than 5 mm.
table() {
  python3 - "$1" <<'EOF'
import json, math, sys
report = json.load(open(sys.argv[1]))
def cell(c):
    if c["samples"] == 0 or c["dpos_cm"] is None:
        return "–"
    left = round(c["unrepaired"] * c["samples"])
    return "%.2f" % c["dpos_cm"] + (" (%d)" % left if left else "")
rows = report["rows"]
b = rows[0]["buckets"]
print("| method | all (%d samples) | short (%d) | medium (%d) | long (%d) | clean moved > 5 mm |"
      % (rows[0]["samples"], b["short"]["samples"], b["medium"]["samples"], b["long"]["samples"]))
print("|---|---:|---:|---:|---:|---:|")
for r in rows:
    print("| %s | %s | %s | %s | %s | %d (%.3f %%) |" % (r["method"], cell(r), cell(r["buckets"]["short"]),
          cell(r["buckets"]["medium"]), cell(r["buckets"]["long"]), r["clean_moved"], r["clean_moved_pct"]))
EOF
}

OUT="$WORK/tables.md"
: >"$OUT"
for entry in "${SUITE[@]}"; do
  IFS='|' read -r name clean seeds <<<"$entry"
  t0=$(date +%s.%N)
  pairs=() rows=()
  for s in $seeds; do
    x="$P/$name.s$s"
    "$K" repair -q "$x.broken.c3d" --subject "$WORK/$name.json" --threads "$THREADS" -o "$WORK/$name.s$s.repaired.c3d" >/dev/null
    # --gaps-only: missing samples filled, every seen one kept, as the published fillers do.
    "$K" repair -q "$x.broken.c3d" --subject "$WORK/$name.json" --threads "$THREADS" --gaps-only \
      -o "$WORK/$name.s$s.gaps-only.c3d" >/dev/null
    pairs+=(--truth "$x.truth.json" --broken "$x.broken.c3d")
  done
  # Rows in table order, each with one file per seed in the --truth order.
  for s in $seeds; do rows+=(--repaired "kinrepair repair=$WORK/$name.s$s.repaired.c3d"); done
  for s in $seeds; do rows+=(--repaired "kinrepair repair --gaps-only=$WORK/$name.s$s.gaps-only.c3d"); done
  for peer in "${PEER_ROWS[@]}"; do
    IFS='|' read -r row suffix <<<"$peer"
    for s in $seeds; do rows+=(--repaired "$row=$P/$name.s$s.$suffix.c3d"); done
  done
  "$K" score -q --clean "$clean" --subject "$WORK/$name.json" --threads "$THREADS" "${pairs[@]}" "${rows[@]}" \
    --json "$WORK/$name.json.scores" >/dev/null
  printf '%s: %.1f s\n' "$name" "$(echo "$(date +%s.%N) - $t0" | bc)"
  table "$WORK/$name.json.scores" | tee "$WORK/$name.table.md"
  if [ "$PER_SEED" = 1 ]; then
    for s in $seeds; do
      x="$P/$name.s$s"
      "$K" score -q --clean "$clean" --subject "$WORK/$name.json" --threads "$THREADS" --truth "$x.truth.json" \
        --broken "$x.broken.c3d" --repaired "kinrepair repair=$WORK/$name.s$s.repaired.c3d" \
        --repaired "mcrecovery=$x.mcrecovery.c3d" --repaired "PredictMissingMarkers=$x.predictmissingmarkers.c3d" \
        --json "$WORK/seed.json" >/dev/null
      echo "$name seed $s:"
      table "$WORK/seed.json"
    done
  fi
  seeds_text=$(echo "$seeds" | sed 's/ /, /g')
  {
    echo "### $name — seeds $seeds_text, pooled"
    echo
    cat "$WORK/$name.table.md"
    echo
  } >>"$OUT"
done

# Splice the tables between the markers.
total=$(echo "$(date +%s.%N) - $start" | bc)
splice_tables peers-suite "$DOC" "$OUT" "$WORK" "$CHECK"
printf 'peers suite: %.0f s in all\n' "$total"
