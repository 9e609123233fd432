# Sourced by scripts/accuracy-suite.sh and scripts/peers-suite.sh: puts a generated table file into a doc
# between its markers "<!-- NAME:begin (written by scripts/NAME.sh; do not edit) -->" and "<!-- NAME:end -->".
# splice_tables NAME DOC TABLES WORK CHECK
#   CHECK=1: only compare (exit 1 with a diff when DOC would change); else write DOC.
splice_tables() {
  local name=$1 doc=$2 tables=$3 work=$4 check=$5
  local begin="<!-- $name:begin (written by scripts/$name.sh; do not edit) -->" end="<!-- $name:end -->"
  grep -qF "$begin" "$doc" && grep -qF "$end" "$doc" || { echo "$name: markers missing in $doc" >&2; exit 1; }
  awk -v begin="$begin" -v end="$end" -v tables="$tables" '
    $0 == begin { print; print ""; while ((getline line < tables) > 0) print line; skip = 1; next }
    $0 == end { skip = 0 }
    !skip { print }
  ' "$doc" >"$work/spliced.md"
  if [ "$check" = 1 ]; then
    if cmp -s "$work/spliced.md" "$doc"; then echo "$doc is up to date"; else
      diff -u "$doc" "$work/spliced.md" | head -40; echo "$doc would change" >&2; exit 1; fi
  else
    cp "$work/spliced.md" "$doc"
    echo "wrote $doc"
  fi
}
