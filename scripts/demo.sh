#!/usr/bin/env bash
# Set up (idempotent) and run the built-in default scene: Model L3 chute flow, 32 000 grains,
# 50 000 steps on all cores. Results land in out/default/.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
cd "$ROOT"
export OMP_PROC_BIND="${OMP_PROC_BIND:-false}"
exec "$ROOT/build/bagnold" run "$@"
