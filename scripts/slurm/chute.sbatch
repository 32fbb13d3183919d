#!/bin/bash
#SBATCH --job-name=bagnold-chute
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=8      # MPI ranks per node (GPUs: one per GPU, with --gpus-per-node)
#SBATCH --cpus-per-task=4        # OpenMP threads per rank
#SBATCH --time=24:00:00
#SBATCH --signal=TERM@300        # 5 minutes before the limit: bagnold checkpoints and stops
#SBATCH --output=%x-%j.log
# One part of a bagnold run under SLURM (docs/cluster.md). The first part starts the scene; a part
# that finds an unfinished run in OUT (a checkpoint, no summary.txt) continues it from there, on
# any number of ranks, and a part stopped by the time limit queues the next one. Extra arguments
# go to `bagnold run`. Outside SLURM, LAUNCH="mpirun -np N" runs the same lines.
set -uo pipefail
BAGNOLD=${BAGNOLD:-$HOME/bagnold/build/bagnold}      # build-cuda/bagnold for the GPU build
SCENE=${SCENE:-$HOME/bagnold/inputs/L3.toml}
OUT=${OUT:-$PWD/out/$(basename "$SCENE" .toml)}
LAUNCH=${LAUNCH:-srun}
THREADS=${SLURM_CPUS_PER_TASK:-1}
export OMP_NUM_THREADS=$THREADS OMP_PROC_BIND=${OMP_PROC_BIND:-spread} OMP_PLACES=${OMP_PLACES:-threads}
# GPUs: Kokkos gives each rank the device (node-local rank) mod KOKKOS_NUM_DEVICES, the local rank
# taken from SLURM_LOCALID under srun (OMPI_COMM_WORLD_LOCAL_RANK under mpirun)
if [ -n "${SLURM_GPUS_ON_NODE:-}" ]; then export KOKKOS_NUM_DEVICES=$SLURM_GPUS_ON_NODE; fi

if [ -f "$OUT/checkpoint.bin" ] && [ ! -f "$OUT/summary.txt" ]; then
  echo "continuing $OUT from its checkpoint"
  args=(run --restart "$OUT")
else
  args=(run "$SCENE" --out "$OUT")
fi
$LAUNCH "$BAGNOLD" "${args[@]}" --threads "$THREADS" --no-progress "$@"
status=$?
if [ ! -f "$OUT/summary.txt" ] && [ -f "$OUT/checkpoint.bin" ]; then
  echo "not finished: $OUT/checkpoint.bin holds the state to continue from"
  if [ -n "${SLURM_JOB_ID:-}" ] && command -v sbatch > /dev/null; then
    sbatch --export=ALL "${BAGNOLD_JOB_SCRIPT:-$SLURM_SUBMIT_DIR/scripts/slurm/chute.sbatch}" "$@"
  fi
fi
exit $status
