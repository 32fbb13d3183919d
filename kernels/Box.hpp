#pragma once
// The simulation box: periodic in the flagged directions (x and y for a chute), open otherwise.
#include <Kokkos_Core.hpp>

namespace bagnold {

struct Box {
  double lo[3] = {0.0, 0.0, 0.0};
  double hi[3] = {1.0, 1.0, 1.0};
  bool periodic[3] = {true, true, false};
  KOKKOS_INLINE_FUNCTION double length(int d) const { return hi[d] - lo[d]; }
};

}  // namespace bagnold
