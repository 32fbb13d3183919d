#pragma once
// The simulation box: periodic in the flagged directions (x and y for a chute), open otherwise.
// Plain data, Kokkos-free: kernels capture it by value, host-only code reads it.
namespace bagnold {

struct Box {
  double lo[3] = {0.0, 0.0, 0.0};
  double hi[3] = {1.0, 1.0, 1.0};
  bool periodic[3] = {true, true, false};
  double length(int d) const { return hi[d] - lo[d]; }
};

}  // namespace bagnold
