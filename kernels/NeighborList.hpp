#pragma once
// Verlet neighbor list in compressed rows: row i (an owned, moving particle) lists particles
// (owned or ghost) within R_i + R_j + skin, sorted by global id. Frozen particles get empty rows
// (frozen-frozen pairs never appear).
//
// Full list: each moving pair appears in both rows. Every row is summed by its own thread, so
// the force loop needs no atomics and its result depends neither on the thread count nor on the
// rank count. Twice the pair arithmetic.
// Half list: a pair of owned moving grains appears once, in the row of the smaller global id
// (an orientation that survives reordering and migration); a pair with a ghost or a frozen grain
// appears in the owned moving grain's row, as in the full list. The force loop writes both grains
// of an owned pair, so rows run slab by slab in three colours (slabs: the x columns of the cell
// sort, at least one cutoff wide): two slabs of one colour never write the same grain, and the
// order of the sums is fixed by the geometry, not by the thread count. Host backends only.
#include <Kokkos_Core.hpp>
#include <cstdint>

#include "Precision.hpp"

namespace bagnold {

// Whether a slot's u_t may be nonzero. An enum rather than a byte: a store through a byte type
// may alias any object, so after each one the force loop reloaded every View's pointer from its
// functor (perf/README.md).
enum class Touching : std::uint8_t { no = 0, yes = 1 };

template <class MemorySpace, Precision P = Precision::Double>
struct NeighborList {
  // u_t is stored in the precision's Real (kernels/Precision.hpp)
  using ShearView = Kokkos::View<typename PrecisionTraits<P>::Real* [3], MemorySpace>;
  Kokkos::View<int*, MemorySpace> offsets;   // n_owned + 1 row starts
  Kokkos::View<int*, MemorySpace> partners;  // local index (owned or ghost) of each slot
  ShearView shear;                           // contact history u_t per slot, keyed by global ids at rebuilds
  // yes where the slot's u_t may be nonzero: an open contact then costs a 1-byte read instead of
  // a 24-byte store of zeros.
  Kokkos::View<Touching*, MemorySpace> touching;
  Kokkos::View<int*, MemorySpace> padded;      // build scratch: n_rows x row_capacity
  Kokkos::View<int*, MemorySpace> slab_start;  // half list: first row of each slab, n_slabs + 1 entries
  int n_slabs = 0;                             // 0: all rows form one slab
  bool half = false;
  int row_capacity = 16;  // slots per row in the scratch table; raised when a row overflows
  int n_rows = 0;
  int n_slots = 0;
  int builds = 0;
  int regrowths = 0;  // overflows detected (a row longer than row_capacity) and retried
};

// How many rows of the list hold the pair in slot s (row i, partner j): both grains' rows in a
// full list or for a pair with a ghost (whose row sits with its owner), one row otherwise.
template <class MemorySpace>
KOKKOS_INLINE_FUNCTION bool pair_listed_once(bool half, int j, int n_owned,
                                             const Kokkos::View<std::uint8_t*, MemorySpace>& frozen) {
  return frozen(j) || (half && j < n_owned);
}

}  // namespace bagnold
