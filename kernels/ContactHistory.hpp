#pragma once
// Contact history across neighbor rebuilds, keyed by global ids (never by local index or slot).
// Before a rebuild the old list is kept as (owner row, partner gid, u_t) with rows sorted by
// partner gid; after it, each new row finds its old row through the owner's gid and merges.
// Periodic wraps and ghost renumbering therefore leave u_t untouched.
#include "NeighborList.hpp"
#include "Particles.hpp"

namespace bagnold {

template <class MemorySpace>
struct HistorySnapshot {
  Kokkos::View<int*, MemorySpace> offsets;
  Kokkos::View<GlobalId*, MemorySpace> partner_gid;
  Kokkos::View<double* [3], MemorySpace> shear;
  Kokkos::View<int*, MemorySpace> row_of_gid;  // gid -> old row, -1 where none
  int n_rows = 0;  // old rows, and rows of grains that arrived from other ranks since (src/HaloExchange.hpp)
};

// Take the history out of `list` (which is about to be rebuilt) while ghost gids are still valid.
template <class ExecSpace, class MemorySpace>
void save_history(const ExecSpace& space, const Particles<MemorySpace>& p,
                  NeighborList<MemorySpace>& list, GlobalId max_gid, HistorySnapshot<MemorySpace>& snap) {
  std::swap(snap.offsets, list.offsets);
  std::swap(snap.shear, list.shear);
  if (static_cast<int>(snap.partner_gid.extent(0)) < list.n_slots)
    snap.partner_gid = Kokkos::View<GlobalId*, MemorySpace>("HistorySnapshot::partner_gid", list.n_slots + list.n_slots / 5);
  if (static_cast<GlobalId>(snap.row_of_gid.extent(0)) < max_gid + 1)
    snap.row_of_gid = Kokkos::View<int*, MemorySpace>("HistorySnapshot::row_of_gid", max_gid + 1);
  Kokkos::deep_copy(space, snap.row_of_gid, -1);
  snap.n_rows = list.n_rows;
  const auto gid = p.gid;
  const auto partners = list.partners;
  const auto partner_gid = snap.partner_gid;
  const auto row_of_gid = snap.row_of_gid;
  Kokkos::parallel_for(
      "ContactHistory::partner_gids", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_slots),
      KOKKOS_LAMBDA(const int s) { partner_gid(s) = gid(partners(s)); });
  Kokkos::parallel_for(
      "ContactHistory::row_of_gid", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_rows),
      KOKKOS_LAMBDA(const int i) { row_of_gid(gid(i)) = i; });
}

// Fill list.shear for the freshly built list from the snapshot; new pairs start at zero.
template <class ExecSpace, class MemorySpace>
void restore_history(const ExecSpace& space, const Particles<MemorySpace>& p,
                     NeighborList<MemorySpace>& list, const HistorySnapshot<MemorySpace>& snap) {
  if (static_cast<int>(list.shear.extent(0)) < list.n_slots)
    list.shear = Kokkos::View<double* [3], MemorySpace>("NeighborList::shear", list.n_slots + list.n_slots / 5 + 64);
  const auto shear = list.shear;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  const auto gid = p.gid;
  const auto old_offsets = snap.offsets;
  const auto old_gid = snap.partner_gid;
  const auto old_shear = snap.shear;
  const auto row_of_gid = snap.row_of_gid;
  Kokkos::parallel_for(
      "ContactHistory::carry_over", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_rows),
      KOKKOS_LAMBDA(const int i) {
        const int old_row = row_of_gid(gid(i));
        int k = old_row >= 0 ? old_offsets(old_row) : 0;
        const int k_end = old_row >= 0 ? old_offsets(old_row + 1) : 0;
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const GlobalId g = gid(partners(s));
          while (k < k_end && old_gid(k) < g) ++k;
          const bool found = k < k_end && old_gid(k) == g;
          for (int d = 0; d < 3; ++d) shear(s, d) = found ? old_shear(k, d) : 0.0;
        }
      });
}

}  // namespace bagnold
