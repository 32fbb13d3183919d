#!/usr/bin/env bash
# Side by side on this machine, in one run: LAMMPS's bench/in.chute (32 000 grains) for N steps
# (default 1000) in bagnold at 1 and 2 OpenMP threads and in Debian's lmp on 1 and 2 MPI ranks.
# Prints steps/s, atom-steps/s and each bagnold figure as a ratio to lmp on 1 rank. Loop times
# only (set-up excluded on both sides), thermo output only at the end on both sides. Not a gate:
# a measurement to record in perf/README.md.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
STEPS="${1:-1000}"
OUT="${OUT:-$ROOT/out/perf-lammps}"
"$ROOT/scripts/setup.sh" > /dev/null
command -v lmp > /dev/null || { echo "lmp not found (apt-get install lammps)" >&2; exit 1; }
rm -rf "$OUT"; mkdir -p "$OUT/lmp"
export OMP_PROC_BIND="${OMP_PROC_BIND:-false}"
atoms=32000

gunzip -c "$ROOT/inputs/data/data.chute.gz" > "$OUT/lmp/data.chute"
sed -e "s/^run .*/run $STEPS/" -e "s/^thermo .*/thermo $STEPS/" "$ROOT/tests/data/lammps-bench-chute/in.chute" > "$OUT/lmp/in.chute"
lmp_rate() {  # ranks -> steps/s from the "Loop time of T on P procs for N steps" line
  local ranks=$1 log="$OUT/lmp/log.$1"
  if [ "$ranks" = 1 ]; then
    (cd "$OUT/lmp" && OMP_NUM_THREADS=1 lmp -in in.chute -log "$log" > /dev/null)
  else
    (cd "$OUT/lmp" && OMP_NUM_THREADS=1 mpirun --allow-run-as-root --oversubscribe -np "$ranks" lmp -in in.chute -log "$log" > /dev/null)
  fi
  awk '/^Loop time of/ {print $9 / $4}' "$log"
}
bagnold_rate() {  # threads -> steps/s from summary.txt
  local threads=$1
  "$ROOT/build/bagnold" run "$ROOT/inputs/lammps-bench-chute.toml" --steps "$STEPS" --threads "$threads" \
      --thermo-every "$STEPS" --out "$OUT/bagnold-$threads" --no-progress > /dev/null
  awk '/^steps_per_second:/ {print $2}' "$OUT/bagnold-$threads/summary.txt"
}

lmp1=$(lmp_rate 1)
lmp2=$(lmp_rate 2)
b1=$(bagnold_rate 1)
b2=$(bagnold_rate 2)
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'), $(date -u +%Y-%m-%d)"
echo "benchmark: bench/in.chute, $atoms grains, $STEPS steps (neighbor rebuilds included)"
printf '%-24s %12s %16s %14s\n' "code" "steps/s" "atom-steps/s" "vs lmp 1 rank"
row() { awk -v name="$1" -v r="$2" -v n="$atoms" -v ref="$lmp1" 'BEGIN { printf "%-24s %12.1f %16.3e %14.2f\n", name, r, r * n, r / ref }'; }
row "lmp, 1 rank" "$lmp1"
row "lmp, 2 ranks (mpirun)" "$lmp2"
row "bagnold, 1 thread" "$b1"
row "bagnold, 2 threads" "$b2"
echo "bagnold phases (1 thread, seconds):"
grep '^seconds_' "$OUT/bagnold-1/summary.txt" | sed 's/^seconds_/  /'
