#!/usr/bin/env bash
# On the GPU machine: perf/gpu/run.py over gpu-bundle/ (made beforehand by perf/gpu/pack.sh and
# carried along), results in $OUT (gpu.md, gpu.json, gpu.log). Arguments go to run.py.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
[ -d gpu-bundle/bin ] || { echo "run.sh: no gpu-bundle/: run perf/gpu/pack.sh on the CPU machine and carry it" >&2; exit 1; }
PYTHONUNBUFFERED=1 exec python3 perf/gpu/run.py "$@"
