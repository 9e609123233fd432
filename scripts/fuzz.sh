#!/usr/bin/env bash
# Runs every libFuzzer target in BUILD_DIR for SECONDS each, seeded with small real files, as many
# targets at once as there are cores.
# Usage: scripts/fuzz.sh BUILD_DIR SECONDS DATA_DIR
set -euo pipefail
build_dir=$1 seconds=$2 data_dir=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Seed files per target: the data folder's files of that format, small ones only (fast fuzzing).
# Longest input per target: C3D seeds are whole files of up to a few hundred KB.
max_len() {
  case $1 in
    c3d_fuzz) echo 400000 ;;
    *) echo 65536 ;;
  esac
}

seed_pattern() {
  case $1 in
    c3d_fuzz) echo '*.[cC]3[dD]' ;;
    trc_fuzz) echo '*.trc' ;;
    bvh_fuzz) echo '*.bvh' ;;
    asf_fuzz) echo '*.asf' ;;
    amc_fuzz) echo '*.amc' ;;
    subject_fuzz) echo '*.json' ;;
    decisions_fuzz) echo '*.decisions.json' ;;
    *) echo '' ;;
  esac
}

# One target per core at a time (each still runs SECONDS of its own); results printed in order.
jobs=$(nproc)
run_one() {
  local fuzzer=$1 name corpus pattern
  name=$(basename "$fuzzer")
  corpus="$work/$name"
  mkdir -p "$corpus"
  pattern=$(seed_pattern "$name")
  if [[ -n "$pattern" && -d "$data_dir" ]]; then
    find "$data_dir" -name "$pattern" -size -400k -print0 | head -z -n 40 | xargs -0 -r cp -t "$corpus" 2>/dev/null || true
  fi
  # Subject files: the shipped templates too.
  if [[ $name == subject_fuzz ]]; then cp "$(dirname "$0")"/../templates/*.json "$corpus"/; fi
  echo "-- $name: $(ls "$corpus" | wc -l) seeds, ${seconds} s" >"$work/$name.summary"
  if ASAN_OPTIONS=detect_leaks=1 "$fuzzer" "$corpus" -max_total_time="$seconds" -max_len="$(max_len "$name")" \
        -rss_limit_mb=2048 -timeout=10 -print_final_stats=0 -artifact_prefix="$work/$name-" >"$work/$name.log" 2>&1; then
    { grep -E 'Done [0-9]+ runs' "$work/$name.log" | tail -n 1 || tail -n 1 "$work/$name.log"; } >>"$work/$name.summary"
  else
    { echo "FAILED: $name"; tail -n 40 "$work/$name.log"; } >>"$work/$name.summary"
    touch "$work/$name.failed"
  fi
}

fuzzers=()
for fuzzer in "$build_dir"/fuzz/*_fuzz; do
  [[ -x "$fuzzer" ]] || continue
  fuzzers+=("$fuzzer")
  while (($(jobs -rp | wc -l) >= jobs)); do wait -n || true; done
  run_one "$fuzzer" &
done
wait

status=0
for fuzzer in "${fuzzers[@]}"; do
  name=$(basename "$fuzzer")
  cat "$work/$name.summary"
  if [[ -e "$work/$name.failed" ]]; then
    mkdir -p fuzz-artifacts && cp "$work/$name"-crash-* "$work/$name"-leak-* "$work/$name"-timeout-* "$work/$name"-oom-* fuzz-artifacts/ 2>/dev/null || true
    status=1
  fi
done
exit $status
