#!/usr/bin/env bash
# On the GPU machine: unpacks gpu-bundle/bundle.tar.xz (made beforehand by perf/gpu/pack.sh and
# carried along) and runs perf/gpu/run.py over it; results in $OUT (gpu.md, gpu.json, gpu.log).
# Arguments go to run.py.
set -uo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
archive=gpu-bundle/bundle.tar.xz
[ -f "$archive" ] || { echo "run.sh: no $archive: run perf/gpu/pack.sh on the CPU machine and carry gpu-bundle" >&2; exit 1; }
bundle="${TMPDIR:-/tmp}/bagnold-bundle"
rm -rf "$bundle" && mkdir -p "$bundle" && xz -dc "$archive" | tar -C "$bundle" -xf - || { echo "run.sh: cannot unpack $archive" >&2; exit 1; }
PYTHONUNBUFFERED=1 exec python3 perf/gpu/run.py --bundle "$bundle" "$@"
