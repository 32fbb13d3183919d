#pragma once
// Reorder owned particles by cell at neighbor rebuilds, so that grains close in space are close
// in memory and the contact loop's partner reads hit cache. Contact history is keyed by global
// ids (ContactHistory.hpp), so a reordering needs nothing from it. The order within a cell is by
// global id, so the result depends neither on the thread count nor on the order before. Cells
// are numbered with x slowest, so each x column of cells is one range of indices: a slab of the
// half list's force loop.
#include "Box.hpp"
#include "GroupByKey.hpp"
#include "NeighborBuild.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// What a sort leaves for the force loop: the first particle of each x column of cells
// (n_slabs + 1 entries), the slabs of a half list. The sort's own scratch lives only while it runs
// (peak memory).
template <class MemorySpace>
struct SortScratch {
  Kokkos::View<int*, MemorySpace> slab_start;
  int n_slabs = 0;
};

namespace detail {

template <class View>
KOKKOS_INLINE_FUNCTION void copy_entry(const View& dst, int k, const View& src, int j) {
  if constexpr (View::rank == 1) {
    dst(k) = src(j);
  } else {
    for (int d = 0; d < static_cast<int>(src.extent(1)); ++d) dst(k, d) = src(j, d);
  }
}

// a(k) <- a(order(k)) for k < n, through a scratch copy that lives only for this field.
template <class ExecSpace, class View, class Order>
void gather_in_order(const ExecSpace& space, const View& a, const Order& order, int n) {
  const View tmp(Kokkos::view_alloc(Kokkos::WithoutInitializing, "SpatialSort::scratch"), n);
  Kokkos::parallel_for(
      "SpatialSort::gather", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(const int k) { copy_entry(tmp, k, a, order(k)); });
  Kokkos::parallel_for(
      "SpatialSort::copy_back", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(const int k) { copy_entry(a, k, tmp, k); });
}

}  // namespace detail

template <class ExecSpace, class MemorySpace, Precision P>
void sort_owned_by_cell(const ExecSpace& space, Particles<MemorySpace, P>& p, const Box& box, double width,
                        SortScratch<MemorySpace>& s) {
  const int n = p.n_owned;
  if (n == 0) {
    s.n_slabs = 0;
    return;
  }
  const auto x = p.x;
  const detail::Bounds extent = detail::bounds(space, x, n);
  const double zlo = extent.lo[2], zhi = extent.hi[2];
  const double lo[3] = {box.lo[0], box.lo[1], zlo};
  const double range[3] = {box.length(0), box.length(1), zhi - zlo};
  int nc[3];
  long total = 1;
  for (int d = 0; d < 3; ++d) {
    nc[d] = range[d] > width ? static_cast<int>(range[d] / width) : 1;
    if (d == 2 && total * nc[d] > 4L * n + 64)
      nc[d] = static_cast<int>((4L * n + 64) / total) > 0 ? static_cast<int>((4L * n + 64) / total) : 1;
    total *= nc[d];
  }
  const int n_cells = static_cast<int>(total);
  Kokkos::View<int*, MemorySpace> key(Kokkos::view_alloc(Kokkos::WithoutInitializing, "SpatialSort::key"), n), count,
      start, order;
  const double l0 = lo[0], l1 = lo[1], l2 = lo[2];
  const double i0 = nc[0] / range[0], i1 = nc[1] / range[1], i2 = range[2] > 0 ? nc[2] / range[2] : 0.0;
  const int n0 = nc[0], n1 = nc[1], n2 = nc[2];
  Kokkos::parallel_for(
      "SpatialSort::keys", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int i) {
        int c[3] = {static_cast<int>((x(i, 0) - l0) * i0), static_cast<int>((x(i, 1) - l1) * i1),
                    static_cast<int>((x(i, 2) - l2) * i2)};
        const int m[3] = {n0, n1, n2};
        for (int d = 0; d < 3; ++d) c[d] = c[d] < 0 ? 0 : (c[d] >= m[d] ? m[d] - 1 : c[d]);
        key(i) = (c[0] * n1 + c[1]) * n2 + c[2];  // x slowest: an x column of cells is one index range
      });
  group_by_key(space, key, n, n_cells, count, start, order);
  if (static_cast<int>(s.slab_start.extent(0)) < n0 + 1)
    s.slab_start = Kokkos::View<int*, MemorySpace>("SpatialSort::slab_start", n0 + 1);
  s.n_slabs = n0;
  const auto slab_start = s.slab_start;
  const int column = n1 * n2;
  Kokkos::parallel_for(
      "SpatialSort::slab_starts", Kokkos::RangePolicy<ExecSpace>(space, 0, n0 + 1),
      KOKKOS_LAMBDA(const int k) { slab_start(k) = start(k * column); });
  const auto gid = p.gid;
  Kokkos::parallel_for(
      "SpatialSort::order_cells", Kokkos::RangePolicy<ExecSpace>(space, 0, n_cells), KOKKOS_LAMBDA(const int c) {
        // by global id: the order is a function of the positions alone, so a restart from a
        // checkpoint (or any thread count) sums a half list's forces in the same order
        for (int a = start(c) + 1; a < start(c + 1); ++a) {
          const int v = order(a);
          const GlobalId g = gid(v);
          int b = a;
          while (b > start(c) && gid(order(b - 1)) > g) {
            order(b) = order(b - 1);
            --b;
          }
          order(b) = v;
        }
      });
  // every array an owned grain carries, as migration moves them (Particles::for_each_reordered_field)
  p.for_each_reordered_field([&](const char*, auto& view) { detail::gather_in_order(space, view, order, n); });
}

}  // namespace bagnold
