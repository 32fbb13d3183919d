#!/usr/bin/env bash
# A 4-rank run killed in the middle of writing a checkpoint, a snapshot and run.h5
# (BAGNOLD_FAULT, src/base/FaultPoint.hpp: the process ends there as a kill would) leaves the
# previous complete files: the checkpoint before, the snapshots before, a run.h5 and run.xmf that
# h5dump and the tests read; and a restart continues to the same final.dump, byte for byte, as
# the uninterrupted 4-rank run (reference: that run).
set -euo pipefail
bagnold=$1
source_dir=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
pass() { echo "ok: $*"; }
mpi=(mpirun --oversubscribe -np 4 -x OMP_NUM_THREADS=1 -x OMP_PROC_BIND=false)
scene="$source_dir/inputs/lammps-bench-chute.toml"
# the full list: the same bits on any rank count and across restarts
common=(--steps 1200 --thermo-every 100 --no-progress --set run.neighbor_list=full
        --set output.checkpoint_every=300 --set output.snapshot_every=200)
"${mpi[@]}" "$bagnold" run "$scene" --out "$work/straight" "${common[@]}" > /dev/null 2>&1 || fail "the straight run failed"

# NAME:K  the point and its occurrence;  STEP  the step the checkpoint left behind must be at;
# FILE  the half-written temporary file the kill leaves
for fault in "checkpoint:2 300 checkpoint.bin.tmp" "snapshot:3 300 snapshots/step_0000000600.h5.tmp" "run.h5:4 300 run.h5.tmp"; do
  set -- $fault
  dir="$work/${1%%:*}"
  if "${mpi[@]}" -x BAGNOLD_FAULT="$1" "$bagnold" run "$scene" --out "$dir" "${common[@]}" > "$dir.log" 2>&1; then
    fail "$1: the run was not stopped"
  fi
  grep -q "BAGNOLD_FAULT: ending at ${1%%:*}" "$dir.log" || fail "$1: the fault point was not reached"
  [ ! -f "$dir/summary.txt" ] || fail "$1: summary.txt written by a run that did not finish"
  [ -f "$dir/$3" ] || fail "$1: no half-written $3: the kill was not in mid-write"
  [ ! -f "$dir/${3%.tmp}" ] || [ "$3" != "snapshots/step_0000000600.h5.tmp" ] || fail "$1: the half-written snapshot was renamed into place"
  if command -v h5dump > /dev/null; then
    h5dump -H "$dir/run.h5" > /dev/null 2>&1 || fail "$1: run.h5 unreadable"
    for f in "$dir"/snapshots/step_*.h5; do
      h5dump -H "$f" > /dev/null 2>&1 || fail "$1: $(basename "$f") unreadable"
    done
  fi
  # run.xmf names only complete snapshot files
  for f in $(sed -n 's|.*>\(snapshots/step_[0-9]*\.h5\):/x<.*|\1|p' "$dir/run.xmf"); do
    [ -f "$dir/$f" ] || fail "$1: run.xmf names $f, which is not there"
  done
  "${mpi[@]}" "$bagnold" run --restart "$dir" "${common[@]}" > "$dir.restart.log" 2>&1 || fail "$1: the restart failed"
  grep -q "restarted from .* at step $2 " "$dir.restart.log" || fail "$1: not restarted from step $2: $(grep restarted "$dir.restart.log")"
  cmp -s "$work/straight/final.dump" "$dir/final.dump" || fail "$1: the restarted run's final.dump differs"
  [ "$(ls "$dir"/snapshots/step_*.h5 | wc -l)" = 6 ] || fail "$1: the restarted run has not all 6 snapshots"
  pass "$1: killed in mid-write, the previous files complete, the restart from step $2 reaches the same final.dump"
done
