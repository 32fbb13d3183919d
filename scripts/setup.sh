#!/usr/bin/env bash
# bagnold set-up from nothing on Debian 12: Debian packages, Kokkos 3.4.01 built from Debian's
# trilinos source package into a project-local prefix, then bagnold itself with CMake.
# Idempotent: a second call only checks that everything is up to date.
#
#   scripts/setup.sh            OpenMP + Serial build in build/
#   scripts/setup.sh --only-bagnold   the bagnold program alone, and only the packages it needs
#                               (no tests or benchmarks): the demo's set-up
#   scripts/setup.sh --tests    also what only the tests use (h5py and matplotlib for the Python example,
#                               ParaView for its XDMF reader)
#   scripts/setup.sh --cuda     also the CUDA variant (compile and link only) in build-cuda/; nvcc from
#                               $CUDA_HOME/bin, else PATH, else /usr/local/cuda/bin; the GPU
#                               architecture from $BAGNOLD_CUDA_ARCH (a Kokkos_ARCH_* name, default
#                               AMPERE80: Kokkos 3.4 knows no Hopper, and an H100 or H200 runs the
#                               compute_80 PTX that this build also carries)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
DEPS="$ROOT/.deps"
KOKKOS_VERSION=3.4.01
JOBS="${JOBS:-$(nproc)}"
WANT_CUDA=0
WANT_TESTS=0
ONLY_BAGNOLD=0
for arg in "$@"; do
  case "$arg" in
    --cuda) WANT_CUDA=1 ;;
    --tests) WANT_TESTS=1 ;;
    --only-bagnold) ONLY_BAGNOLD=1 ;;
    *) echo "setup.sh: unknown argument '$arg' (known: --cuda, --tests, --only-bagnold)" >&2; exit 2 ;;
  esac
done

log() { printf '[setup %d:%02d] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"; }  # minutes:seconds since the start
# need_root WHAT: SUDO is empty as root, else sudo; without either, a clear stop
need_root() {
  SUDO=""
  [ "$(id -u)" = 0 ] && return
  command -v sudo > /dev/null || {
    echo "setup.sh: $1 needs root, and this machine has no sudo: run scripts/setup.sh as root once" \
         "(or have an administrator do so); later runs need no root" >&2
    exit 1
  }
  SUDO=sudo
}

# ---------------------------------------------------------------- Debian packages
# what bagnold and `bagnold analyze` need (dpkg-dev and xz-utils unpack trilinos's source package),
# then what the tests and benchmarks add
PACKAGES=(build-essential cmake dpkg-dev xz-utils libopenmpi-dev openmpi-bin libhdf5-dev
          libeigen3-dev libtomlplusplus-dev libcli11-dev nlohmann-json3-dev zlib1g-dev gnuplot-nox)
((ONLY_BAGNOLD)) || PACKAGES+=(libgtest-dev libbenchmark-dev lammps python3 hdf5-tools clang-format)
((WANT_TESTS)) && PACKAGES+=(python3-h5py python3-matplotlib paraview python3-paraview)  # ParaView: pvbatch reads run.xmf
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  log "installing Debian packages: ${missing[*]}"
  need_root "installing Debian packages (${missing[*]})"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
else
  log "Debian packages: up to date"
fi

# ---------------------------------------------------------------- Kokkos source
# Debian ships Kokkos only as part of trilinos: packages/kokkos comes out of its source tarball.
KOKKOS_SRC="$DEPS/src/kokkos-$KOKKOS_VERSION"
if [ ! -f "$KOKKOS_SRC/CMakeLists.txt" ]; then
  mkdir -p "$DEPS/src/apt"
  if ! ls "$DEPS"/src/apt/trilinos_*.orig.tar.* >/dev/null 2>&1; then
    if ! apt-cache showsrc trilinos >/dev/null 2>&1 || [ -z "$(apt-cache showsrc trilinos 2>/dev/null)" ]; then
      # deb-src twins of the machine's own binary sources (deb822 stanzas and one-line entries)
      log "adding deb-src entries for the machine's configured apt sources"
      need_root "adding deb-src entries to /etc/apt/sources.list.d"
      src_entries="$(for f in /etc/apt/sources.list.d/*.sources; do
                       [ -e "$f" ] && [ "$(basename "$f")" != bagnold-deb-src.sources ] &&
                         awk 'BEGIN { RS = ""; ORS = "\n\n" } /(^|\n)Types:([^\n]* )?deb( |\n|$)/ {
                                sub(/Types:[^\n]*/, "Types: deb-src"); print }' "$f" || true
                     done)"
      list_entries="$(grep -hE '^deb[[:space:]]' /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
                      sed 's/^deb[[:space:]]/deb-src /' || true)"
      if [ -z "$src_entries" ] && [ -z "$list_entries" ]; then
        echo "setup.sh: no apt source is configured to take a deb-src entry from (see /etc/apt/sources.list.d)" >&2
        exit 1
      fi
      [ -n "$src_entries" ] && printf '%s\n' "$src_entries" | $SUDO tee /etc/apt/sources.list.d/bagnold-deb-src.sources >/dev/null
      [ -n "$list_entries" ] && printf '%s\n' "$list_entries" | $SUDO tee /etc/apt/sources.list.d/bagnold-deb-src.list >/dev/null
      $SUDO apt-get update -q
    fi
    log "downloading Debian's trilinos source package (about 166 MB)"
    (cd "$DEPS/src/apt" && apt-get source --download-only -q trilinos)
  fi
  tarball="$(ls "$DEPS"/src/apt/trilinos_*.orig.tar.* | head -n 1)"
  log "extracting packages/kokkos from $(basename "$tarball")"
  tmp="$DEPS/src/extract.$$"
  rm -rf "$tmp"; mkdir -p "$tmp"
  tar -xf "$tarball" -C "$tmp" --wildcards '*/packages/kokkos/*'
  found="$(find "$tmp" -type d -path '*/packages/kokkos' | head -n 1)"
  grep -q "Kokkos_VERSION_MAJOR 3" "$found/CMakeLists.txt" || { echo "setup.sh: unexpected Kokkos in $tarball" >&2; exit 1; }
  rm -rf "$KOKKOS_SRC"; mv "$found" "$KOKKOS_SRC"; rm -rf "$tmp"
fi

# ---------------------------------------------------------------- Kokkos builds
# build_kokkos NAME CMAKE_ARGS... : configure, build and install into $DEPS/NAME once.
build_kokkos() {
  local name="$1"; shift
  local prefix="$DEPS/$name" stamp="$DEPS/$name/.bagnold-stamp"
  local patches=""
  [ "$name" != "${name%cuda}" ] && patches="$(ls "$ROOT"/patches/kokkos-*.patch 2>/dev/null || true)"
  local want="$KOKKOS_VERSION $* $(cat $patches < /dev/null | sha1sum | cut -c1-12)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    log "Kokkos ($name): up to date"; return
  fi
  local src="$DEPS/src/kokkos-$name"
  rm -rf "$src" "$DEPS/build-$name" "$prefix"
  cp -r "$KOKKOS_SRC" "$src"
  for p in $patches; do
    log "applying $(basename "$p")"
    patch -d "$src" -p1 -s < "$p"
  done
  log "building Kokkos ($name)"
  cmake -S "$src" -B "$DEPS/build-$name" -DCMAKE_BUILD_TYPE=Release \
        -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_CXX_STANDARD=17 "$@" > "$DEPS/build-$name.log"
  cmake --build "$DEPS/build-$name" -j "$JOBS" >> "$DEPS/build-$name.log"
  cmake --install "$DEPS/build-$name" >> "$DEPS/build-$name.log"
  echo "$want" > "$stamp"
}

build_kokkos openmp -DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_OPENMP=ON

# ---------------------------------------------------------------- bagnold
configure_and_build() {
  local dir="$1"; shift
  local cache="$dir/CMakeCache.txt" options=() target=()
  if ((ONLY_BAGNOLD)); then
    target=(--target bagnold)
    [ -f "$cache" ] || options+=(-DBAGNOLD_ENABLE_TESTS=OFF -DBAGNOLD_ENABLE_PERF=OFF)
  elif grep -qE '^BAGNOLD_ENABLE_(TESTS|PERF):BOOL=OFF$' "$cache" 2>/dev/null; then
    options+=(-DBAGNOLD_ENABLE_TESTS=ON -DBAGNOLD_ENABLE_PERF=ON)  # a build first set up for the demo alone
  fi
  # the tests cover every precision mode; a build set up for the demo alone keeps double
  if ((WANT_TESTS)) && ! grep -qiE '^BAGNOLD_ALL_PRECISIONS:BOOL=(ON|1|TRUE|YES|Y)$' "$cache" 2>/dev/null; then
    options+=(-DBAGNOLD_ALL_PRECISIONS=ON)
  fi
  if [ ! -f "$cache" ] || ((${#options[@]})); then
    [ -f "$cache" ] && log "reconfiguring $(basename "$dir"): ${options[*]}"
    cmake -S "$ROOT" -B "$dir" -DCMAKE_BUILD_TYPE=Release "$@" "${options[@]}" > /dev/null
  fi
  log "building bagnold in $(basename "$dir")"
  local status=0
  cmake --build "$dir" -j "$JOBS" "${target[@]}" > "$dir/build.log" 2>&1 || status=$?
  grep -E 'error:|warning:' "$dir/build.log" | head -n 40 || true
  if [ "$status" != 0 ]; then echo "setup.sh: build failed in $dir (see $dir/build.log)" >&2; exit "$status"; fi
}
configure_and_build "$ROOT/build" -DKokkos_ROOT="$DEPS/openmp"

if ((WANT_CUDA)); then
  NVCC=""
  for candidate in "${CUDA_HOME:+$CUDA_HOME/bin/nvcc}" "$(command -v nvcc || true)" /usr/local/cuda/bin/nvcc; do
    [ -n "$candidate" ] && [ -x "$candidate" ] && { NVCC="$candidate"; break; }
  done
  [ -n "$NVCC" ] || { echo "setup.sh: --cuda needs nvcc: set CUDA_HOME, put nvcc on PATH, or install CUDA in /usr/local/cuda" >&2; exit 1; }
  export PATH="$(dirname "$NVCC"):$PATH"
  ARCH="${BAGNOLD_CUDA_ARCH:-AMPERE80}"
  log "CUDA: $NVCC, Kokkos_ARCH_$ARCH"
  # AMPERE80: sm_80 machine code plus compute_80 PTX, which the driver compiles for sm_90
  build_kokkos "cuda" -DKokkos_ENABLE_SERIAL=ON -DKokkos_ENABLE_CUDA=ON -DKokkos_ENABLE_CUDA_LAMBDA=ON \
      "-DKokkos_ARCH_$ARCH=ON" -DCMAKE_CXX_COMPILER="$DEPS/src/kokkos-cuda/bin/nvcc_wrapper"
  configure_and_build "$ROOT/build-cuda" -DKokkos_ROOT="$DEPS/cuda" -DCMAKE_CXX_EXTENSIONS=OFF \
      -DCMAKE_CXX_COMPILER="$DEPS/cuda/bin/nvcc_wrapper" -DBAGNOLD_ENABLE_TESTS=ON
fi
log "ready: $ROOT/build/bagnold$( ((WANT_CUDA)) && echo " and $ROOT/build-cuda/bagnold")"
