#!/usr/bin/env bash
# docs/cluster.md's batch script (scripts/slurm/chute.sbatch, the same text) under mpirun as the
# page says: a first part stopped by SIGTERM after a checkpoint, as SLURM's time limit stops it,
# says it is not finished; running the script again continues the run from its checkpoint to the
# same final.dump, byte for byte, as one uninterrupted run on the same ranks (reference: that run).
set -euo pipefail
bagnold=$1
source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
script="$source_dir/scripts/slurm/chute.sbatch"

# the page shows the script as it is
sed -n '/<!-- chute.sbatch begins -->/,/<!-- chute.sbatch ends -->/p' "$source_dir/docs/cluster.md" |
  sed '1,2d;$d' | sed '$d' > "$work/from-doc.sh"
cmp -s "$work/from-doc.sh" "$script" || fail "docs/cluster.md's script differs from scripts/slurm/chute.sbatch"

launch="mpirun --oversubscribe -np 2 -x OMP_NUM_THREADS=1 -x OMP_PROC_BIND=false"
scene="$source_dir/inputs/lammps-bench-chute.toml"
extra=(--steps 6000 --set run.neighbor_list=full --set output.checkpoint_every=500)
$launch "$bagnold" run "$scene" --out "$work/straight" --no-progress "${extra[@]}" > /dev/null 2>&1 ||
  fail "the uninterrupted run failed"

export BAGNOLD="$bagnold" SCENE="$scene" OUT="$work/job" LAUNCH="$launch" OMP_PROC_BIND=false OMP_PLACES=
bash "$script" "${extra[@]}" > "$work/part1.log" 2>&1 &
part1=$!
for _ in $(seq 600); do [ -f "$work/job/checkpoint.bin" ] && break; sleep 0.1; done
[ -f "$work/job/checkpoint.bin" ] || fail "no checkpoint from the first part"
pkill -TERM -P "$part1" mpirun || true  # the time limit's SIGTERM
wait "$part1" || true
[ ! -f "$work/job/summary.txt" ] || fail "the first part finished before the SIGTERM (too fast a machine for this test?)"
grep -q "not finished: .*checkpoint.bin" "$work/part1.log" || fail "the first part did not say it is unfinished"

bash "$script" "${extra[@]}" > "$work/part2.log" 2>&1 || fail "the second part failed: $(tail -n 5 "$work/part2.log")"
grep -q "continuing .* from its checkpoint" "$work/part2.log" || fail "the second part did not continue the run"
[ -f "$work/job/summary.txt" ] || fail "the second part did not finish the run"
cmp -s "$work/straight/final.dump" "$work/job/final.dump" || fail "the continued run's final.dump differs"
echo "ok: the batch script stops at a checkpoint and continues to the uninterrupted run's final state"
