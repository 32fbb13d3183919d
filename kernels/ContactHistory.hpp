#pragma once
// Contact history across neighbor rebuilds, keyed by global ids (never by local index or slot).
// Before a rebuild the open contacts of the old list are kept as rows (partner gid, u_t), one row
// per owned grain, sorted by partner gid and in full orientation: a half list's pair is also
// entered, with -u_t, in its second grain's row, so that each grain carries its whole history
// when it changes rank and a list of either kind can be rebuilt from it. Each owned grain carries
// the index of its snapshot row through the migration and the sort (Particles::history_row; the
// rank that receives a grain appends its row); after the rebuild, each new row merges with its
// owner's old row by partner gid. Periodic wraps, reordering and ghost renumbering therefore
// leave u_t untouched.
#include "NeighborList.hpp"
#include "Particles.hpp"

namespace bagnold {

template <class MemorySpace, Precision P = Precision::Double>
struct HistorySnapshot {
  using ShearView = typename NeighborList<MemorySpace, P>::ShearView;
  Kokkos::View<int*, MemorySpace> offsets;
  Kokkos::View<GlobalId*, MemorySpace> partner_gid;
  ShearView shear;
  Kokkos::View<int*, MemorySpace> own, mirrored;  // scratch: entries per row from its own list row and from partners'
  int n_rows = 0;  // old rows, and rows of grains that arrived from other ranks since (src/engine/HaloExchange.hpp)
};

namespace detail {
// Only a touching slot can hold a nonzero u_t (the contact loop zeroes it when the contact opens),
// so the 1-byte flag is read first and u_t (24 bytes) only for the one slot in seven that touches.
template <class ShearView, class TouchingView>
KOKKOS_INLINE_FUNCTION bool holds_history(const ShearView& shear, const TouchingView& touching, int s) {
  return touching(s) == Touching::yes && (shear(s, 0) != 0.0 || shear(s, 1) != 0.0 || shear(s, 2) != 0.0);
}
}  // namespace detail

// Take the history out of `list` (which is about to be rebuilt) while ghost gids are still valid.
// Only nonzero u_t are kept: a slot that is not a contact holds zeros (ContactForces.hpp).
template <class ExecSpace, class MemorySpace, Precision P>
void save_history(const ExecSpace& space, const Particles<MemorySpace, P>& p, const NeighborList<MemorySpace, P>& list,
                  HistorySnapshot<MemorySpace, P>& snap) {
  using View = Kokkos::View<int*, MemorySpace>;
  const int n_rows = list.n_rows;
  for (View* v : {&snap.offsets, &snap.own, &snap.mirrored})
    if (static_cast<int>(v->extent(0)) < n_rows + 1) *v = View("HistorySnapshot::rows", n_rows + n_rows / 8 + 1);
  snap.n_rows = n_rows;
  const bool mirror = list.half;
  const int n_owned = p.n_owned;
  const auto gid = p.gid;
  const auto frozen = p.frozen;
  const auto list_offsets = list.offsets;
  const auto partners = list.partners;
  const auto list_shear = list.shear;
  const auto list_touching = list.touching;
  const auto offsets = snap.offsets;
  const auto own = snap.own;
  const auto mirrored = snap.mirrored;
  // each owned grain's row in the snapshot, carried through the migration and the sort that
  // follow (Particles::history_row); -1 for a grain the old list did not hold
  const auto history_row = p.history_row;
  Kokkos::parallel_for(
      "ContactHistory::rows", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i) { history_row(i) = i < n_rows ? i : -1; });
  // One pass counts each row's own entries and, for a half list, the mirrored ones its pairs
  // give their partners (atomics); one pass fills both. (Four passes over every slot before, each
  // with a mispredicted branch at every row end: most rows hold three or four slots.)
  Kokkos::deep_copy(space, mirrored, 0);
  Kokkos::parallel_for(
      "ContactHistory::count", Kokkos::RangePolicy<ExecSpace>(space, 0, n_rows), KOKKOS_LAMBDA(const int i) {
        int n = 0;
        for (int s = list_offsets(i); s < list_offsets(i + 1); ++s) {
          if (!detail::holds_history(list_shear, list_touching, s)) continue;
          ++n;
          const int j = partners(s);
          if (mirror && j < n_owned && !frozen(j)) Kokkos::atomic_increment(&mirrored(j));
        }
        own(i) = n;
      });
  int entries = 0;
  Kokkos::parallel_scan(
      "ContactHistory::row_offsets", Kokkos::RangePolicy<ExecSpace>(space, 0, n_rows + 1),
      KOKKOS_LAMBDA(const int i, int& offset, const bool final) {
        const int n = i < n_rows ? own(i) + mirrored(i) : 0;
        if (final) offsets(i) = offset;
        offset += n;
      },
      entries);
  if (static_cast<int>(snap.partner_gid.extent(0)) < entries) {
    // no slack: the snapshot is dropped after every carry-over, so each one is allocated afresh
    // (not zeroed: the fills below write every entry)
    snap.partner_gid = Kokkos::View<GlobalId*, MemorySpace>(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "HistorySnapshot::partner_gid"), entries + 16);
    snap.shear = typename HistorySnapshot<MemorySpace, P>::ShearView(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "HistorySnapshot::shear"), entries + 16);
  }
  const auto partner_gid = snap.partner_gid;
  const auto shear = snap.shear;
  // A half list's pair (i, j) sits in i's row only: enter -u_t in j's row too, so that the
  // snapshot has both orientations; then rows are sorted by partner gid (unique within a row),
  // which undoes the atomics' order.
  Kokkos::deep_copy(space, mirrored, 0);  // now the fill cursor of each row's mirrored entries
  Kokkos::parallel_for(
      "ContactHistory::fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n_rows), KOKKOS_LAMBDA(const int i) {
        int k = offsets(i);
        for (int s = list_offsets(i); s < list_offsets(i + 1); ++s) {
          if (!detail::holds_history(list_shear, list_touching, s)) continue;
          const int j = partners(s);
          partner_gid(k) = gid(j);
          for (int d = 0; d < 3; ++d) shear(k, d) = list_shear(s, d);
          ++k;
          if (mirror && j < n_owned && !frozen(j)) {
            const int m = offsets(j) + own(j) + Kokkos::atomic_fetch_add(&mirrored(j), 1);
            partner_gid(m) = gid(i);
            for (int d = 0; d < 3; ++d) shear(m, d) = -list_shear(s, d);  // u_ji = -u_ij
          }
        }
      });
  if (mirror) {
    Kokkos::parallel_for(
        "ContactHistory::sort_rows", Kokkos::RangePolicy<ExecSpace>(space, 0, n_rows), KOKKOS_LAMBDA(const int i) {
          for (int a = offsets(i) + 1; a < offsets(i + 1); ++a) {
            const GlobalId g = partner_gid(a);
            const double u0 = shear(a, 0), u1 = shear(a, 1), u2 = shear(a, 2);
            int b = a;
            while (b > offsets(i) && partner_gid(b - 1) > g) {
              partner_gid(b) = partner_gid(b - 1);
              for (int d = 0; d < 3; ++d) shear(b, d) = shear(b - 1, d);
              --b;
            }
            partner_gid(b) = g;
            shear(b, 0) = u0, shear(b, 1) = u1, shear(b, 2) = u2;
          }
        });
  }
  // the per-row counts are done with (peak memory: the snapshot is held through the rebuild)
  snap.own = Kokkos::View<int*, MemorySpace>();
  snap.mirrored = Kokkos::View<int*, MemorySpace>();
}

// Fill list.shear for the freshly built list from the snapshot; new pairs start at zero.
template <class ExecSpace, class MemorySpace, Precision P>
void restore_history(const ExecSpace& space, const Particles<MemorySpace, P>& p, NeighborList<MemorySpace, P>& list,
                     const HistorySnapshot<MemorySpace, P>& snap) {
  if (static_cast<int>(list.shear.extent(0)) < list.n_slots) {
    const int capacity = list.n_slots + 64;  // a rebuild frees the old slots first, so no slack is kept
    list.shear = typename NeighborList<MemorySpace, P>::ShearView();  // free the old one first: peak memory
    // (not zeroed: the carry-over below writes every slot of every row)
    list.shear = typename NeighborList<MemorySpace, P>::ShearView(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "NeighborList::shear"), capacity);
    list.touching = Kokkos::View<Touching*, MemorySpace>(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "NeighborList::touching"), capacity);
  }
  const auto shear = list.shear;
  const auto touching = list.touching;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  const auto gid = p.gid;
  const auto old_offsets = snap.offsets;
  const auto old_gid = snap.partner_gid;
  const auto old_shear = snap.shear;
  const auto history_row = p.history_row;
  Kokkos::parallel_for(
      "ContactHistory::carry_over", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_rows), KOKKOS_LAMBDA(const int i) {
        const int old_row = history_row(i);
        int k = old_row >= 0 ? old_offsets(old_row) : 0;
        const int k_end = old_row >= 0 ? old_offsets(old_row + 1) : 0;
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const GlobalId g = gid(partners(s));
          while (k < k_end && old_gid(k) < g) ++k;
          const bool found = k < k_end && old_gid(k) == g;
          for (int d = 0; d < 3; ++d) shear(s, d) = found ? old_shear(k, d) : 0.0;
          touching(s) = found ? Touching::yes : Touching::no;
        }
      });
}

}  // namespace bagnold
