#pragma once
// The host's schedule of a half neighbor list (each pair held once): rows in groups, each group
// in two passes (a branch-free contact test, then the contacts alone in packs of lanes), and the
// rows' slabs in an order that gives every grain's sum the same order on any thread count, bit
// for bit: three colour launches, one sweep on one thread, or one block of slabs per thread.
// Host backends only (Simulation refuses a half list elsewhere).
#include <cstdint>
#include <type_traits>
#include <vector>

#include "../ContactLoop.hpp"
#include "Lanes.hpp"

namespace bagnold::detail {

template <class Fx, class Law, class MemorySpace, class Sink>
struct HalfListSweep : ContactLoop<Fx, Law, MemorySpace, Sink> {
  using Loop = ContactLoop<Fx, Law, MemorySpace, Sink>;
  using Loop::offsets, Loop::partners, Loop::shear, Loop::touching, Loop::law, Loop::dt, Loop::advance_history;
  using Loop::sink, Loop::n_owned, Loop::row, Loop::start_sums, Loop::adds_reaction, Loop::effective_mass;
  using Loop::stress_share, Loop::book_opened;
  using Loop::x, Loop::v, Loop::omega, Loop::force, Loop::torque, Loop::radius, Loop::mass, Loop::frozen;
  using typename Loop::R;
  using typename Loop::Sum;
  // positions and arithmetic in double: the AVX2 forms of the two passes apply (BAGNOLD_AVX2_ROWS)
  static constexpr bool double_rows = std::is_same_v<R, double> && std::is_same_v<typename Fx::Position, double>;

  Kokkos::View<int*, MemorySpace> slab_start;
  int n_slabs = 0, colour = 0;
  int n_blocks = 0;  // BlockSweep: contiguous blocks of slabs, one per thread
  // BlockSweep: progress(t) counts the sweep steps block t has done; boundary_done(t) marks the
  // boundary after block t swept by that block itself (host memory: a half list runs on the host)
  Kokkos::View<int*, Kokkos::HostSpace, Kokkos::MemoryTraits<Kokkos::Unmanaged>> progress{}, boundary_done{};

  // Pass 2 of rows_in_two_passes: up to W = lanes_of<R> of a group's contacts (slots s0 + k[b],
  // n_left of them ahead) computed as one pack through the same contact law, then, lane by lane
  // in slot order, u_t stored and each force added to i and its reaction to j. Spare lanes of the
  // group's last pack repeat its last contact: computed, never stored. Every lane's arithmetic is
  // the scalar one, rounded as it is; only the schedule changes (kernels/Pack.hpp says why).
  KOKKOS_FORCEINLINE_FUNCTION void contacts_in_lanes(const Law& law_, const double dt_, const int s0, const int* row_of,
                                                     const int* k, const int n_left) const {
    using P = Lanes<R>;
    constexpr int W = lanes_of<R>;
    const int used = n_left < W ? n_left : W;
    int slot[W], own[W], other[W];
    bool frozen_other[W];
    Vec3T<P> del, vij, wi, wj, u;
    P ri, rj, meff;
    // the vectors' lanes as rows in registers where the arithmetic is double and the Views are
    // packed (the same values: x_i - x_j and v_i - v_j are formed row by row as lane by lane)
    bool by_rows = false;
#if BAGNOLD_AVX2_ROWS
    if constexpr (W == 4 && double_rows)
      by_rows = x.stride_0() == 3 && v.stride_0() == 3 && (!Fx::rotation || omega.stride_0() == 3) &&
                (!Fx::friction || shear.stride_0() == 3);
#endif
    for (int b = 0; b < W; ++b) {
      const int kb = k[b < used ? b : used - 1];
      const int s = s0 + kb, i = row_of[kb], j = partners(s);
      slot[b] = s;
      own[b] = i;
      other[b] = j;
      frozen_other[b] = frozen(j);
      if (!by_rows) {
        set_lane(del, b, branch<Fx>(load(x, i), load(x, j)));
        set_lane(vij, b, convert<R>(load(v, i)) - convert<R>(load(v, j)));
        if constexpr (Fx::rotation) {
          set_lane(wi, b, convert<R>(load(omega, i)));
          set_lane(wj, b, convert<R>(load(omega, j)));
        }
        if constexpr (Fx::friction) set_lane(u, b, convert<R>(load(shear, s)));
      }
      const R mi = R(mass(i)), mj = R(mass(j));
      set_lane(ri, b, R(radius(i)));
      set_lane(rj, b, R(radius(j)));
      set_lane(meff, b, effective_mass(mi, mj, frozen_other[b]));
    }
#if BAGNOLD_AVX2_ROWS
    if constexpr (W == 4 && double_rows)
      if (by_rows) {
        del = row_difference_columns(x.data(), own, other);
        vij = row_difference_columns(v.data(), own, other);
        if constexpr (Fx::rotation) {
          wi = row_columns(omega.data(), own);
          wj = row_columns(omega.data(), other);
        }
        if constexpr (Fx::friction) u = row_columns(shear.data(), slot);
      }
#endif
    if constexpr (!Fx::rotation) wi = wj = Vec3T<P>{0, 0, 0};
    if constexpr (!Fx::friction) u = Vec3T<P>{0, 0, 0};
    Vec3T<P> fij, tij, tji;
    // (|del|^2 rounded as pass 1's test rounded it: a pair it kept has an overlap of zero or more here)
    const P rsq = squared_distance(del.x, del.y, del.z);
    ContactWork<P> work;  // the budget's terms, lane by lane (with a sink only)
    if constexpr (Sink::active) {
      const Vec3T<P> d = del - P(R(dt_)) * vij;  // the pair at the step's start (the drift moved it by dt v_ij)
      work.overlap_before = ri + rj - square_root(norm2(d));
    }
    contact_force<Fx, true, Sink::active>(law_, del, rsq, ri, rj, P(4) * ri * rj / (ri + rj), vij, wi, wj, meff,
                                          P(R(dt_)), advance_history, u, fij, tij, tji, &work);
    for (int b = 0; b < used; ++b) {
      const int i = own[b], j = other[b];
      if constexpr (Fx::friction) store(shear, slot[b], lane(u, b));  // (pass 1 marked the slot touching)
      const Vec3T<R> f = lane(fij, b);
      const bool reaction = adds_reaction(j, frozen_other[b]);
      if constexpr (Sink::active) {
        sink.contact(load(x, i), convert<double>(lane(del, b)), convert<double>(f),
                     stress_share(frozen_other[b], reaction));
        if (sink.budget) {
          ContactWork<R> w;
          for (int t = 0; t < budget::kContactTerms; ++t) w.term[t] = lane(work.term[t], b);
          sink.book(i, j, reaction, stress_share(frozen_other[b], reaction), w);
        }
      }
      accumulate(force, i, convert<Sum>(f));
      if (Fx::rotation) accumulate(torque, i, convert<Sum>(lane(tij, b)));
      // j always takes a sum, zero where the reaction is not this row's (j frozen or a ghost):
      // a select instead of a mispredicted branch. Adding an exact zero leaves a frozen grain's
      // zero force, and a ghost's unused one, as they were.
      const Vec3T<Sum> zero{0, 0, 0};
      accumulate(force, j, reaction ? -convert<Sum>(f) : zero);
      if (Fx::rotation) accumulate(torque, j, reaction ? convert<Sum>(lane(tji, b)) : zero);
    }
  }

  // Half list (host backends): rows [first, last) in groups of up to group_slots slots, each group
  // in two passes. Pass 1 tests every slot of the group without a branch and lists the contacts
  // (and the slots whose contact just opened); pass 2 computes the contacts alone and adds each
  // to i and its reaction to j straight away, in slot order. With a branch per slot and per row
  // end, mispredictions took about a quarter of the loop: most slots are not contacts, in no
  // pattern, and rows are short (perf/README.md). Sums run in slot order, the same on any thread
  // count. A row longer than a group runs alone through row().
  static constexpr int group_slots = 256;
  KOKKOS_INLINE_FUNCTION void rows_in_two_passes(const int first, const int last) const {
    int row_of[group_slots + 1];  // the row of each slot of the group
    int contact[group_slots];     // the group's contacts, as slots counted from the group's first
    int opened[group_slots];      // slots whose contact opened this step
    const Law law_ = law;
    const double dt_ = dt;
    for (int i0 = first; i0 < last;) {
      const int s0 = offsets(i0);
      if (offsets(i0 + 1) - s0 > group_slots) {
        row(i0++);
        continue;
      }
      int i1 = i0 + 1;
      while (i1 < last && offsets(i1 + 1) - s0 <= group_slots) ++i1;
      const int n = offsets(i1) - s0;
      // each slot's row: a mark where every row after the first starts, then a running sum
      for (int k = 0; k <= n; ++k) row_of[k] = 0;
      for (int i = i0 + 1; i < i1; ++i) row_of[offsets(i) - s0] += 1;
      for (int k = 0, i = i0; k < n; ++k) row_of[k] = (i += row_of[k]);

      int n_contacts = 0, n_opened = 0;
      int k = 0;
#if BAGNOLD_AVX2_ROWS
      if constexpr (double_rows)
        if (x.stride_0() == 3)
          k = contact_tests_in_lanes<Fx::friction>(
              x.data(), radius.data(), partners.data() + s0, row_of,
              Fx::friction ? reinterpret_cast<std::uint8_t*>(touching.data()) + s0 : nullptr, s0, n, contact,
              n_contacts, opened, n_opened);
#endif
      for (; k < n; ++k) {
        const int s = s0 + k;
        const int i = row_of[k];
        const int j = partners(s);
        const Vec3T<R> del = branch<Fx>(load(x, i), load(x, j));
        const R radsum = R(radius(i)) + R(radius(j));
        // (a NaN counts as a contact, as in row(); the multiply-adds written out, as the packed test has them)
        const bool in_contact = !(squared_distance(del.x, del.y, del.z) >= radsum * radsum);
        contact[n_contacts] = k;
        n_contacts += in_contact;
        if constexpr (Fx::friction) {
          opened[n_opened] = s;
          n_opened += (touching(s) == Touching::yes) & !in_contact;
          touching(s) = Touching(in_contact);
        }
      }
      if constexpr (Sink::active)
        if (sink.budget)
          for (int m = 0; m < n_opened; ++m) book_opened(row_of[opened[m] - s0], partners(opened[m]), opened[m]);
      for (int m = 0; m < n_opened; ++m) store(shear, opened[m], Vec3{0.0, 0.0, 0.0});
      // what pass 2 reads of each contact and pass 1 did not (u_t, v_j, w_j), asked for ahead:
      // u_t's slots lie sparse (one slot in seven is a contact) and missed the cache
      for (int m = 0; m < n_contacts; ++m) {
        const int s = s0 + contact[m], j = partners(s);
        if constexpr (Fx::friction) prefetch(&shear(s, 0));
        prefetch(&v(j, 0));
        if constexpr (Fx::rotation) prefetch(&omega(j, 0));
      }

      for (int m = 0; m < n_contacts; m += lanes_of<R>)
        contacts_in_lanes(law_, dt_, s0, row_of, contact + m, n_contacts - m);
      i0 = i1;
    }
  }

  struct Slab {};  // half list: every row of slab colour + 3 k, in order
  KOKKOS_INLINE_FUNCTION void operator()(Slab, const int k) const {
    const int slab = colour + 3 * k;
    const int first = n_slabs > 0 ? slab_start(slab) : 0;
    const int last = n_slabs > 0 ? slab_start(slab + 1) : n_owned;
    rows_in_two_passes(first, last);
  }

  // Half list on one thread: every slab in one sweep, ordered so that slabs within reach of each
  // other (a row in slab k holds partners in slabs k-1 to k+1) still run in their colours' order,
  // so every grain's sum has the three-colour launch's order, bit for bit, while the slabs just
  // read are still in cache: 0, 3, 1, 6, 4, 2, 9, 7, 5, ... (slab 3m at step m, 3m+1 at m+1, 3m+2 at m+2).
  // Each slab's sums start (StartSums) in the same sweep, just before the first of the three slabs
  // whose rows add to it: slab 3m, for slabs 3m-1, 3m and 3m+1.
  struct OneSweep {};
  KOKKOS_INLINE_FUNCTION void operator()(OneSweep, const int) const {
    for (int m = 0; 3 * m - 4 < n_slabs; ++m) {
      for (int slab = 3 * m - 1; slab <= 3 * m + 1; ++slab)
        if (slab >= 0 && slab < n_slabs)
          for (int i = slab_start(slab); i < slab_start(slab + 1); ++i) start_sums(i);
      for (const int slab : {3 * m, 3 * m - 2, 3 * m - 4})
        if (slab >= 0 && slab < n_slabs) rows_in_two_passes(slab_start(slab), slab_start(slab + 1));
    }
  }

  // Half list on T threads: the same sweep in T contiguous blocks of slabs at once, still with
  // every grain's sum in the colours' order, bit for bit. Blocks begin at slabs b ≡ 0 (mod 3) and
  // hold at least 6. A row of slab k adds to slabs k−1 to k+1, which must take their sums in
  // colour order (0, 1, 2); at the boundary b between two blocks that order needs slab b's rows
  // (the upper block's first) before those of b−2, slab b+1's before those of b−1, and b−2's
  // before b−4's. So each block first sweeps all its slabs but its last b−4, b−2, b−1; then, once
  // the next block has swept b and b+1 (its first two sweep steps: it says so in progress), it
  // runs b−2, b−4 and b−1 itself. Every block then sweeps as many slabs as its extent. A boundary
  // whose next block was not that far yet (the blocks ran one after another on one thread, say)
  // is left to a second launch (BoundaryAfter), which waits for nothing. In the colour launches
  // every slab waited for the previous colour, and each launch read the particle data again
  // (perf/README.md).
  KOKKOS_INLINE_FUNCTION int block_start(const int t) const { return 3 * ((t * n_slabs) / (3 * n_blocks)); }
  KOKKOS_INLINE_FUNCTION void boundary_slabs(const int b) const {
    for (const int slab : {b - 2, b - 4, b - 1}) rows_in_two_passes(slab_start(slab), slab_start(slab + 1));
  }
  struct BlockSweep {};
  KOKKOS_INLINE_FUNCTION void operator()(BlockSweep, const int t) const {
    const int lo = block_start(t);
    const int hi = t + 1 < n_blocks ? block_start(t + 1) : n_slabs;
    const int held = t + 1 < n_blocks ? hi - 4 : hi;  // the slabs from here on wait for the boundary, but for hi − 3
    // sums start as in OneSweep, but slab lo − 1 is this block's to start (its first writer is
    // slab lo, here, at step 0) and hi − 1 the next block's (the boundary writes it only after
    // that block's step 1)
    const int starts_from = t > 0 ? lo - 1 : lo, starts_to = t + 1 < n_blocks ? hi - 1 : hi;
    for (int m = 0; lo + 3 * m - 4 < hi; ++m) {
      for (int slab = lo + 3 * m - 1; slab <= lo + 3 * m + 1; ++slab)
        if (slab >= starts_from && slab < starts_to)
          for (int i = slab_start(slab); i < slab_start(slab + 1); ++i) start_sums(i);
      for (const int offset : {3 * m, 3 * m - 2, 3 * m - 4}) {
        const int slab = lo + offset;
        if (offset < 0 || slab >= hi || (slab >= held && slab != hi - 3)) continue;
        rows_in_two_passes(slab_start(slab), slab_start(slab + 1));
      }
      Kokkos::memory_fence();  // (this step's sums are in memory before the next block reads the count)
      Kokkos::atomic_fetch_add(&progress(t), 1);
    }
    if (t + 1 < n_blocks && Kokkos::atomic_fetch_add(&progress(t + 1), 0) >= 2) {
      Kokkos::memory_fence();
      boundary_slabs(hi);
      boundary_done(t) = 1;
    }
  }
  struct BoundaryAfter {};
  KOKKOS_INLINE_FUNCTION void operator()(BoundaryAfter, const int t) const {
    if (!boundary_done(t)) boundary_slabs(block_start(t + 1));
  }

  struct StartSums {};
  KOKKOS_INLINE_FUNCTION void operator()(StartSums, const int i) const { start_sums(i); }
};

// A half list's forces: one sweep on one thread; one block of at least 6 slabs per thread where
// the box has that many (BlockSweep, which starts the sums itself); the three colours one after
// another otherwise.
template <class ExecSpace, class Fx, class Law, class MemorySpace, class Sink, Precision P>
void compute_half_list_forces(const ExecSpace& space, const ContactLoop<Fx, Law, MemorySpace, Sink>& rows,
                              const NeighborList<MemorySpace, P>& list) {
  using Sweep = HalfListSweep<Fx, Law, MemorySpace, Sink>;
  Sweep sweep{rows, list.slab_start, list.n_slabs};
  const int n_owned = rows.n_owned;
  if (ExecSpace::concurrency() == 1 && list.n_slabs > 0) {
    Kokkos::parallel_for("ContactForces::compute_half",
                         Kokkos::RangePolicy<ExecSpace, typename Sweep::OneSweep>(space, 0, 1), sweep);
    return;
  }
  const int blocks = ExecSpace::concurrency() < list.n_slabs / 6 ? ExecSpace::concurrency() : list.n_slabs / 6;
  if (blocks >= 2) {
    sweep.n_blocks = blocks;
    std::vector<int> flags(2 * blocks, 0);  // (the host's own memory: a half list runs on the host)
    sweep.progress = decltype(sweep.progress)(flags.data(), blocks);
    sweep.boundary_done = decltype(sweep.boundary_done)(flags.data() + blocks, blocks);
    Kokkos::parallel_for("ContactForces::compute_half",
                         Kokkos::RangePolicy<ExecSpace, typename Sweep::BlockSweep>(space, 0, blocks), sweep);
    space.fence();
    bool all_done = true;
    for (int t = 0; t + 1 < blocks; ++t) all_done = all_done && sweep.boundary_done(t);
    if (!all_done)
      Kokkos::parallel_for("ContactForces::compute_half",
                           Kokkos::RangePolicy<ExecSpace, typename Sweep::BoundaryAfter>(space, 0, blocks - 1), sweep);
    return;
  }
  Kokkos::parallel_for("ContactForces::start_sums",
                       Kokkos::RangePolicy<ExecSpace, typename Sweep::StartSums>(space, 0, n_owned), sweep);
  const int slabs = list.n_slabs > 0 ? list.n_slabs : 1;
  for (int colour = 0; colour < 3 && colour < slabs; ++colour) {
    sweep.colour = colour;
    Kokkos::parallel_for("ContactForces::compute_half",
                         Kokkos::RangePolicy<ExecSpace, typename Sweep::Slab>(space, 0, (slabs - colour + 2) / 3),
                         sweep);
  }
}

}  // namespace bagnold::detail
