#!/usr/bin/env bash
# bagnold installed and used from outside its tree: `cmake --install` into a fresh prefix, the
# installed binary runs its default scene from the prefix's data (started from another folder,
# with the source folder out of reach of its name), and a consumer project (tests/install/) builds
# with find_package(bagnold) and runs a scene through the library.
# Usage: test_install.sh BUILD_DIR SOURCE_DIR KOKKOS_DIR CXX_COMPILER CMAKE
set -u
BUILD=$1 SRC=$2 KOKKOS_DIR=$3 CXX=$4 CMAKE=${5:-cmake}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
fails=0
fail() { echo "FAIL: $*"; fails=$((fails + 1)); }
pass() { echo "ok: $*"; }
PREFIX="$WORK/prefix"

"$CMAKE" --install "$BUILD" --prefix "$PREFIX" > "$WORK/install.log" 2>&1 && pass "cmake --install" ||
  { echo "FAIL: cmake --install: $(tail -5 "$WORK/install.log")"; exit 1; }
for f in bin/bagnold share/bagnold/inputs/default.toml share/bagnold/reference/lammps-bench-chute/log.chute.ref \
         include/bagnold/run/Driver.hpp include/bagnold/kernels/Vec3.hpp; do
  [ -e "$PREFIX/$f" ] || fail "not installed: $f"
done
[ -n "$(find "$PREFIX" -path '*/cmake/bagnold/bagnoldConfig.cmake')" ] || fail "not installed: bagnoldConfig.cmake"

# the installed binary takes its default scene from the prefix
(cd "$WORK" && OMP_NUM_THREADS=1 "$PREFIX/bin/bagnold" run --steps 100 --out "$WORK/run" --no-progress > "$WORK/run.log" 2>&1)
scene=$(sed -n 's/^scene: //p' "$WORK/run/summary.txt" 2>/dev/null)
[ "$scene" = "$PREFIX/share/bagnold/inputs/default.toml" ] && pass "installed bagnold runs the prefix's default scene" ||
  fail "installed bagnold ran '$scene' ($(tail -3 "$WORK/run.log"))"

# a consumer project against find_package(bagnold)
"$CMAKE" -S "$SRC/tests/install" -B "$WORK/consumer" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$CXX" \
      -DCMAKE_PREFIX_PATH="$PREFIX" -DKokkos_DIR="$KOKKOS_DIR" > "$WORK/configure.log" 2>&1 &&
  "$CMAKE" --build "$WORK/consumer" > "$WORK/build.log" 2>&1 && pass "a consumer builds with find_package(bagnold)" ||
  { fail "consumer: $(tail -n 15 "$WORK/configure.log"; tail -n 15 "$WORK/build.log" 2>/dev/null)"; }
if [ -x "$WORK/consumer/consumer" ]; then
  OMP_NUM_THREADS=1 OMP_PROC_BIND=false "$WORK/consumer/consumer" "$WORK/crun" > "$WORK/consumer.log" 2>&1
  rc=$?
  steps=$(sed -n 's/^steps_done: //p' "$WORK/crun/summary.txt" 2>/dev/null)
  [ $rc -eq 0 ] && [ "$steps" = 200 ] && grep -q "^bagnold .* (commit " "$WORK/consumer.log" &&
    pass "the consumer ran 200 steps through the library: $(grep "^bagnold" "$WORK/consumer.log" | head -n 1)" ||
    fail "consumer run: rc $rc, steps_done '$steps': $(tail -5 "$WORK/consumer.log")"
fi
[ $fails -eq 0 ] && echo "all install checks passed" || echo "$fails install checks failed"
exit $((fails > 0))
