#pragma once
// Counting sort of indices by a small integer key (a cell): the shared step of cell binning and
// of the spatial reordering. `start` gets n_keys + 1 entries; order[start[c], start[c+1]) holds
// the indices with key c (in no particular order within a key: atomics fill it).
#include <Kokkos_Core.hpp>

namespace bagnold {

template <class ExecSpace, class MemorySpace>
void group_by_key(const ExecSpace& space, const Kokkos::View<int*, MemorySpace>& key, int n, int n_keys,
                  Kokkos::View<int*, MemorySpace>& count, Kokkos::View<int*, MemorySpace>& start,
                  Kokkos::View<int*, MemorySpace>& order) {
  if (static_cast<int>(count.extent(0)) < n_keys + 1) {
    count = Kokkos::View<int*, MemorySpace>("GroupByKey::count", n_keys + 1);
    start = Kokkos::View<int*, MemorySpace>("GroupByKey::start", n_keys + 1);
  } else {
    Kokkos::deep_copy(space, count, 0);
  }
  if (static_cast<int>(order.extent(0)) < n) order = Kokkos::View<int*, MemorySpace>("GroupByKey::order", n + n / 8);
  const auto c = count;
  const auto s = start;
  const auto o = order;
  Kokkos::parallel_for(
      "GroupByKey::count", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(const int i) { Kokkos::atomic_increment(&c(key(i))); });
  Kokkos::parallel_scan(
      "GroupByKey::starts", Kokkos::RangePolicy<ExecSpace>(space, 0, n_keys + 1),
      KOKKOS_LAMBDA(const int k, int& offset, const bool final) {
        const int m = k < n_keys ? c(k) : 0;
        if (final) {
          s(k) = offset;
          if (k < n_keys) c(k) = 0;  // reused as the fill cursor below
        }
        offset += m;
      });
  Kokkos::parallel_for(
      "GroupByKey::fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(const int i) { o(s(key(i)) + Kokkos::atomic_fetch_add(&c(key(i)), 1)) = i; });
}

}  // namespace bagnold
