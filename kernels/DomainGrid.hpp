#pragma once
// The spatial decomposition: the box cut into ranks[0] x ranks[1] blocks in x and y, each block
// the full height in z. A chute is statistically uniform in x and y, so equal blocks carry equal
// work; in z the density runs from the packed base to the dilute free surface and the pile's
// top moves, so blocks in z would be unequal and would need rebalancing. Rank r sits at
// (r mod ranks[0], r / ranks[0]). Plain data: kernels capture it by value.
#include <Kokkos_Core.hpp>

#include "Box.hpp"

namespace bagnold {

struct DomainGrid {
  Box box;
  int ranks[3] = {1, 1, 1};
  int coord[3] = {0, 0, 0};  // this rank's block

  int n_ranks() const { return ranks[0] * ranks[1] * ranks[2]; }
  int rank_of(int cx, int cy) const { return cx + ranks[0] * cy; }
  static DomainGrid of(const Box& box, int rx, int ry, int rank) {
    DomainGrid g;
    g.box = box;
    g.ranks[0] = rx;
    g.ranks[1] = ry;
    g.coord[0] = rank % rx;
    g.coord[1] = rank / rx;
    return g;
  }

  // Face c of the blocks in direction d (c = 0 .. ranks[d]); the outer faces are the box's own.
  KOKKOS_INLINE_FUNCTION double face(int d, int c) const {
    if (c <= 0) return box.lo[d];
    if (c >= ranks[d]) return box.hi[d];
    return box.lo[d] + (box.hi[d] - box.lo[d]) * c / ranks[d];
  }
  KOKKOS_INLINE_FUNCTION double lo(int d) const { return face(d, coord[d]); }
  KOKKOS_INLINE_FUNCTION double hi(int d) const { return face(d, coord[d] + 1); }
  // Block coordinate holding position xd (clamped: grains outside an open box belong to the edge block).
  KOKKOS_INLINE_FUNCTION int block_of(int d, double xd) const {
    const int n = ranks[d];
    if (n == 1) return 0;
    int c = static_cast<int>((xd - box.lo[d]) / (box.hi[d] - box.lo[d]) * n);
    c = c < 0 ? 0 : (c >= n ? n - 1 : c);
    while (c > 0 && xd < face(d, c)) --c;  // the faces decide, not the rounding of the division
    while (c < n - 1 && xd >= face(d, c + 1)) ++c;
    return c;
  }
  KOKKOS_INLINE_FUNCTION int owner(double x, double y) const { return block_of(0, x) + ranks[0] * block_of(1, y); }
  // The neighbor block in direction d, side -1 or +1: its rank, or -1 past an open face.
  int neighbor(int d, int side) const {
    int c[3] = {coord[0], coord[1], coord[2]};
    c[d] += side;
    if (c[d] < 0 || c[d] >= ranks[d]) {
      if (!box.periodic[d]) return -1;
      c[d] = (c[d] + ranks[d]) % ranks[d];
    }
    return rank_of(c[0], c[1]);
  }
  // This block's own box: the sort's cell grid covers it only.
  Box block_box() const {
    Box b = box;
    for (int d = 0; d < 2; ++d) b.lo[d] = lo(d), b.hi[d] = hi(d);
    return b;
  }
};

}  // namespace bagnold
