#!/usr/bin/env bash
# Everything perf/gpu/run.py needs on the GPU machine, made here on a CPU machine beforehand: the
# CUDA build's binaries, the shared libraries they load (the GPU machine is a different, bare
# image: no HDF5, Open MPI, toml++ or curl there), and the CPU runs its correctness check compares
# with. They are staged in build-cuda/bundle/ and travel as gpu-bundle/bundle.tar.xz (git-ignored;
# about a quarter of their size, so that checkout and bundle stay under 64 MiB). Then prints what to run on the GPU machine.
#
#   perf/gpu/pack.sh          builds (scripts/setup.sh --cuda) if needed, then packs
#
# The bundle is checked before it is called ready: every library each binary needs must resolve
# inside it, except the C library's own (libc, libm, ...), which the GPU machine's newer glibc serves.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUNDLE="$ROOT/build-cuda/bundle"
log() { echo "[pack] $*"; }

"$ROOT/scripts/setup.sh" --cuda
rm -rf "$BUNDLE"
mkdir -p "$BUNDLE/bin" "$BUNDLE/lib" "$BUNDLE/ref"

binaries=("$ROOT/build-cuda/bagnold" "$ROOT/build-cuda/tests/bagnold_tests" "$ROOT/build-cuda/perf/device_bandwidth")
for b in "${binaries[@]}"; do
  [ -x "$b" ] || { echo "pack.sh: $b is missing (the CUDA build did not make it)" >&2; exit 1; }
  strip -o "$BUNDLE/bin/$(basename "$b")" "$b"
done

# The C library's parts come from the machine that runs the binaries; everything else travels.
glibc='^(linux-vdso|ld-linux|libc|libm|libdl|libpthread|librt|libresolv|libutil)\.so'
for b in "$BUNDLE"/bin/*; do
  ldd "$b" | awk '$2 == "=>" && $3 ~ /^\// {print $1, $3}'
done | sort -u | while read -r name path; do
  if [[ ! "$name" =~ $glibc ]]; then cp -L "$path" "$BUNDLE/lib/$name"; fi
done
for b in "$BUNDLE"/bin/*; do
  missing="$(LD_LIBRARY_PATH="$BUNDLE/lib" ldd "$b" | awk '$2 == "=>" {print $1, $3}' | grep -v "$BUNDLE/lib/" |
             grep -Ev "$glibc" || true)"
  if [ -n "$missing" ]; then echo "pack.sh: $(basename "$b") would load from outside the bundle:" >&2; echo "$missing" >&2; exit 1; fi
done

# The CPU side of the CPU/GPU comparison: the benchmark's 1000 steps on the host (OpenMP build),
# and the same with starting positions shifted by up to 1e-13 d (the chaos floor).
log "CPU reference runs of the LAMMPS benchmark (1000 steps)"
export OMP_PROC_BIND="${OMP_PROC_BIND:-false}"
for variant in cpu cpu-jitter; do
  jitter=0; [ "$variant" = cpu-jitter ] && jitter=1e-13
  "$ROOT/build/bagnold" run "$ROOT/inputs/lammps-bench-chute.toml" --out "$BUNDLE/ref/$variant" --no-progress \
      --set run.neighbor_list=full --position-jitter "$jitter" > "$BUNDLE/ref/$variant.log"
  rm -f "$BUNDLE/ref/$variant"/run.h5 "$BUNDLE/ref/$variant"/run.xmf "$BUNDLE/ref/$variant"/final.data
done

# The binaries know the source folder they were built from (the default scene, the tests' data);
# run.py links that path to the repository copy it finds itself in on the GPU machine.
{
  echo "source_dir: $ROOT"
  echo "commit: $(git -C "$ROOT" rev-parse HEAD)$(git -C "$ROOT" diff --quiet HEAD || echo ' (with uncommitted changes)')"
  echo "packed: $(date -u +%Y-%m-%dT%H:%M:%SZ) on $(hostname)"
  echo "nvcc: $(/usr/local/cuda/bin/nvcc --version | tail -n 2 | head -n 1)"
  echo "kokkos_arch: $(grep -o '^#define KOKKOS_ARCH_[A-Z0-9_]*' "$ROOT/.deps/cuda/include/KokkosCore_config.h" | cut -d' ' -f2 | tr '\n' ' ')"
} > "$BUNDLE/MANIFEST"
log "compressing $(du -sm "$BUNDLE" | cut -f1) MiB"
rm -rf "$ROOT/gpu-bundle"
mkdir -p "$ROOT/gpu-bundle"
tar -C "$BUNDLE" -cf - . | xz -T0 -6 > "$ROOT/gpu-bundle/bundle.tar.xz"
cp "$BUNDLE/MANIFEST" "$ROOT/gpu-bundle/"
size_kib="$(du -sk "$ROOT/gpu-bundle" | cut -f1)"
tree_kib="$(git -C "$ROOT" ls-files -z | xargs -0 du -ck 2>/dev/null | tail -n 1 | cut -f1)"
log "gpu-bundle/: $((size_kib / 1024)) MiB (the repository's tracked files: $((tree_kib / 1024)) MiB; 64 MiB travel in all)"
if ((size_kib + tree_kib > 60 * 1024)); then echo "pack.sh: bundle and tree exceed 60 MiB" >&2; exit 1; fi
cat <<EOF
[pack] ready. Copy this checkout with gpu-bundle/ to the GPU machine and run there, from its
root (about 8 minutes):
  perf/gpu/run.sh
then copy its files (gpu.md, gpu.json, gpu.log) into perf/results/.
EOF
