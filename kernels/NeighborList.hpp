#pragma once
// Verlet neighbor list in compressed rows: row i (an owned, moving particle) lists every
// particle (owned or ghost) within R_i + R_j + skin, sorted by global id. Full list: each moving
// pair appears in both rows, so the force loop needs no atomics and its result does not depend
// on the thread count. Frozen particles get empty rows (frozen-frozen pairs never appear).
#include <Kokkos_Core.hpp>

namespace bagnold {

template <class MemorySpace>
struct NeighborList {
  Kokkos::View<int*, MemorySpace> offsets;    // n_owned + 1 row starts
  Kokkos::View<int*, MemorySpace> partners;   // local index (owned or ghost) of each slot
  Kokkos::View<double* [3], MemorySpace> shear;  // contact history u_t per slot, keyed by global ids at rebuilds
  Kokkos::View<int*, MemorySpace> padded;     // build scratch: n_rows x row_capacity
  int row_capacity = 16;  // slots per row in the scratch table; raised when a row overflows
  int n_rows = 0;
  int n_slots = 0;
  int builds = 0;
  int regrowths = 0;  // overflows detected (a row longer than row_capacity) and retried
};

}  // namespace bagnold
