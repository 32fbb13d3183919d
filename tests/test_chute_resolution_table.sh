#!/usr/bin/env bash
# perf/results/chute_resolution.{md,csv} are what perf/chute_resolution --report makes of the rows
# committed beside them (perf/results/chute_resolution_rows/): rebuilt here and compared, all but
# the report's machine-and-date line.
#   tests/test_chute_resolution_table.sh SOURCE_DIR
set -euo pipefail
ROOT="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
python3 "$ROOT/perf/chute_resolution" --report --work "$ROOT/perf/results/chute_resolution_rows" \
  --out "$out" > /dev/null
bad=0
cmp -s "$out/chute_resolution.csv" "$ROOT/perf/results/chute_resolution.csv" ||
  { echo "perf/results/chute_resolution.csv differs from what the rows give"; bad=1; }
if ! diff <(grep -v '^machine: ' "$out/chute_resolution.md") \
          <(grep -v '^machine: ' "$ROOT/perf/results/chute_resolution.md") > "$out/md.diff"; then
  echo "perf/results/chute_resolution.md differs from what the rows give:"; cat "$out/md.diff"; bad=1
fi
[ "$bad" = 0 ] && echo "chute_resolution table: rebuilt from its rows, the same"
exit "$bad"
