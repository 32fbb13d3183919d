#!/usr/bin/env bash
# Set up (idempotent), run the built-in default scene (a steady Model L3 chute flow from a
# shipped state, 20 time units with profiles) and draw its profiles: velocity, packing fraction,
# shear rate, stress and the Mohr angle against height, as PNGs in out/default/analysis/ (relative
# to the folder it is started from). Extra arguments go to `bagnold run` (another scene,
# --set KEY=VALUE, --out DIR, ...).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh" --only-bagnold
export OMP_PROC_BIND="${OMP_PROC_BIND:-false}"
log="$(mktemp)"
trap 'rm -f "$log"' EXIT
"$ROOT/build/bagnold" run "$@" | tee "$log"
out="$(sed -n 's|^results in \(.*\)/ (.*|\1|p' "$log" | tail -n 1)"
[ -n "$out" ] || { echo "demo.sh: the run did not say where its results are" >&2; exit 1; }
"$ROOT/build/bagnold" analyze "$out"
echo "profiles: $out/analysis/vx.png, phi.png, stress.png (all: ls $out/analysis/*.png)"
