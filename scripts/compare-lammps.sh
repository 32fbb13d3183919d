#!/usr/bin/env bash
# bagnold against LAMMPS on bench/in.chute (1000 steps, LAMMPS conventions), next to the chaos
# floor: the same comparison between two bagnold runs whose starting positions differ by 1e-13 d.
# With --with-lmp it also runs Debian's `lmp` here and compares with that fresh output.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${OUT:-$ROOT/out/compare-lammps}"
"$ROOT/scripts/setup.sh" > /dev/null
export OMP_PROC_BIND="${OMP_PROC_BIND:-false}"
B="$ROOT/build/bagnold"
mkdir -p "$OUT"
"$B" run "$ROOT/inputs/lammps-bench-chute.toml" --out "$OUT/bagnold" --no-progress > "$OUT/bagnold.log"
"$B" run "$ROOT/inputs/lammps-bench-chute.toml" --out "$OUT/bagnold-jitter" --position-jitter 1e-13 --no-progress > "$OUT/jitter.log"
echo "== bagnold vs LAMMPS reference (tests/data/lammps-bench-chute)"
"$B" compare "$OUT/bagnold"
echo
echo "== chaos floor: bagnold vs bagnold with starting positions shifted by up to 1e-13 d"
"$B" compare "$OUT/bagnold" --against "$OUT/bagnold-jitter"
if [ "${1:-}" = "--with-lmp" ]; then
  command -v lmp > /dev/null || { echo "lmp not found (apt-get install lammps)" >&2; exit 1; }
  work="$OUT/lmp"; rm -rf "$work"; mkdir -p "$work"
  gunzip -c "$ROOT/inputs/data/data.chute.gz" > "$work/data.chute"
  cp "$ROOT/tests/data/lammps-bench-chute/in.chute.ref" "$work/"
  (cd "$work" && OMP_NUM_THREADS=1 lmp -in in.chute.ref -log log.lammps > /dev/null)
  echo
  echo "== bagnold vs a fresh lmp run on this machine"
  "$B" compare "$OUT/bagnold" --log "$work/log.lammps" --dump "$work/dump.chute.ref"
fi
