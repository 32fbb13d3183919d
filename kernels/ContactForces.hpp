#pragma once
// The generic contact loop: neighbor access, contact history and accumulation for any contact
// law and any compile-time set of effects, over a full or a half neighbor list; no atomics.

#include <cstdint>
#include <type_traits>
#include <vector>

#include "ContactLaws.hpp"
#include "Effects.hpp"
#include "NeighborList.hpp"
#include "Pack.hpp"
#include "Particles.hpp"
#include "Profiles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// Force and torque of one contact on particle i, with the history u advanced in place, all in
// the run's arithmetic R = Fx::Real (kernels/Precision.hpp); torque_j is the torque the same
// contact puts on j (a half list adds it there; it is dead code otherwise).
// del = x_i - x_j, vij = v_i - v_j; meff per the paper (moving particle's mass against a frozen one).
// d_eff is the diameter in the Hertz factor sqrt(delta/d_eff): 4 R_i R_j/(R_i + R_j) for two
// grains (d for equal ones), 4 R_i against a flat wall (rj = 0 there).
// SelectCap: the Coulomb cap by selects instead of a branch (the host's two-pass contact loop,
// where it measured faster; in the one-pass row the branch did, perf/README.md).
// R may also be a pack of lanes (kernels/Pack.hpp: W contacts at once, SelectCap then required).
template <class Fx, bool SelectCap = false, class Law, class R = typename Fx::Real>
KOKKOS_FORCEINLINE_FUNCTION void contact_force(const Law& law, Vec3T<R> del, R rsq, R ri, R rj, R d_eff,
                                          Vec3T<R> vij, Vec3T<R> wi, Vec3T<R> wj, R meff, R dt,
                                          bool advance_history, Vec3T<R>& u, Vec3T<R>& force, Vec3T<R>& torque,
                                          Vec3T<R>& torque_j) {
  const R r = square_root(rsq);
  const R rinv = R(1) / r;
  const Vec3T<R> n = del * rinv;
  const R overlap = ri + rj - r;
  const R f = law.scale(overlap, d_eff);
  const R vn = dot(vij, n);
  const R fn = law.normal(f, overlap, vn, meff);
  force = fn * n;
  torque = Vec3T<R>{0, 0, 0};
  torque_j = Vec3T<R>{0, 0, 0};
  if constexpr (Fx::tangential) {
    // The paper's r_ij/2, generalised to unequal grains as each centre's share of r_ij up to the
    // contact point (exactly r/2 for equal ones; R_i to within the overlap in general).
    const R arm_i = (Fx::lever == LeverArm::Radius) ? ri : r * (ri / (ri + rj));
    const R arm_j = (Fx::lever == LeverArm::Radius) ? rj : r * (rj / (ri + rj));
    Vec3T<R> vt = vij - vn * n;
    if constexpr (Fx::rotation) vt -= cross(arm_i * wi + arm_j * wj, n);

    const R kt = R(law.p.kt), gamma_t = R(law.p.gamma_t);
    Vec3T<R> ft{0, 0, 0};
    if constexpr (Fx::friction) {
      if (advance_history) {
        if constexpr (Fx::update == HistoryUpdate::Lammps) {
          u += dt * vt;
          u -= dot(u, n) * n;
        } else {
          u += dt * (vt - (dot(u, vij) * rinv) * n);
        }
      }
      ft = -(f * kt) * u;
    }
    if constexpr (Fx::tangential_damping) ft -= (f * gamma_t * meff) * vt;

    // Coulomb: |F_t| <= mu |F_n|, F_n including its damping part.
    const R ft2 = norm2(ft);
    const R ft_max = R(law.p.mu) * absolute(fn);
    const auto slides = ft2 > ft_max * ft_max;
    if (SelectCap || any(slides)) {  // (with SelectCap every contact computes the ratio; selects keep a sticking one's values)
      const R ratio = choose(slides, ft_max / square_root(ft2), R(1));
      if constexpr (Fx::friction && Fx::truncate) {
        // proportional loading: shrink u_t so that the spring and damping parts give the capped force
        if constexpr (Fx::tangential_damping) {
          const Vec3T<R> damping_part = (gamma_t * meff / kt) * vt;
          const Vec3T<R> capped = ratio * (u + damping_part) - damping_part;
          u = choose(slides, capped, u);
        } else {
          const Vec3T<R> capped = ratio * u;
          u = choose(slides, capped, u);
        }
      }
      const Vec3T<R> ft_capped = ratio * ft;
      ft = choose(slides, ft_capped, ft);
    }
    force += ft;
    if constexpr (Fx::rotation) {
      const Vec3T<R> n_x_ft = cross(n, ft);  // j sees -n and -F_t: the same product
      torque = -arm_i * n_x_ft;
      torque_j = -arm_j * n_x_ft;
    }
  }
}

// The branch vector x_i - x_j in the run's arithmetic: formed in double and then rounded (relative
// coordinates: double and mixed), or from positions rounded as float storage would hold them.
template <class Fx>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<typename Fx::Real> branch(Vec3 xi, Vec3 xj) {
  using R = typename Fx::Real;
  using P = typename Fx::Position;
  return convert<R>(convert<P>(xi) - convert<P>(xj));
}

namespace detail {

// a hint to load the line at p into cache (host compilers that have it; nothing elsewhere)
KOKKOS_FORCEINLINE_FUNCTION void prefetch(const void* p) {
#if defined(__GNUC__) && !defined(__CUDA_ARCH__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

#if BAGNOLD_HOST_PACKS && defined(__x86_64__) && defined(__AVX2__) && defined(__FMA__)
// AVX2 forms, in double, of the two passes' gathers: four slots' rows of x, v, ω and u_t loaded
// as vectors and turned into lanes in registers
#define BAGNOLD_AVX2_ROWS 1
// for each 4-bit mask: its set lanes in order (then lane 0 as filler), and one byte per lane
// holding the lane's bit (the touching flags of four slots)
struct LaneTables {
  int order[16][4];
  std::uint32_t bytes[16];
};
constexpr LaneTables make_lane_tables() {
  LaneTables t{};
  for (int m = 0; m < 16; ++m) {
    int n = 0;
    for (int b = 0; b < 4; ++b)
      if ((m >> b) & 1) {
        t.order[m][n++] = b;
        t.bytes[m] |= 1u << (8 * b);
      }
  }
  return t;
}
inline constexpr LaneTables lane_tables = make_lane_tables();

// Rows (x, y, z) of Views packed three doubles a row, for the four lanes of a pack: packed_row(p, i)
// is (p[3i], p[3i+1], p[3i+2], 0), and columns() turns four rows into the Vec3 whose lane b is
// row b. In registers: lanes set one by one went through the stack, each pack a load that waits
// for four stores it cannot forward from.
KOKKOS_FORCEINLINE_FUNCTION __m256d packed_row(const double* p, const int i) {
  return _mm256_maskload_pd(p + 3L * i, _mm256_setr_epi64x(-1, -1, -1, 0));
}
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> columns(const __m256d r0, const __m256d r1, const __m256d r2,
                                                          const __m256d r3) {
  using P = Pack<double, 4>;
  using V = P::V;
  const __m256d xz01 = _mm256_unpacklo_pd(r0, r1), y01 = _mm256_unpackhi_pd(r0, r1);
  const __m256d xz23 = _mm256_unpacklo_pd(r2, r3), y23 = _mm256_unpackhi_pd(r2, r3);
  return {P::of((V)_mm256_permute2f128_pd(xz01, xz23, 0x20)), P::of((V)_mm256_permute2f128_pd(y01, y23, 0x20)),
          P::of((V)_mm256_permute2f128_pd(xz01, xz23, 0x31))};
}
// lane b: row index[b] of p; and row own[b] minus row other[b] (x_i - x_j, v_i - v_j)
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> row_columns(const double* p, const int* index) {
  return columns(packed_row(p, index[0]), packed_row(p, index[1]), packed_row(p, index[2]), packed_row(p, index[3]));
}
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> row_difference_columns(const double* p, const int* own, const int* other) {
  auto difference = [&](const int b) { return _mm256_sub_pd(packed_row(p, own[b]), packed_row(p, other[b])); };
  return columns(difference(0), difference(1), difference(2), difference(3));
}

// Pass 1 of rows_in_two_passes four slots at a time (AVX2, positions and radii in double, x
// packed three doubles a row): slots k .. k+3 of the group (partners and touching from the
// group's first slot, row_of[k] each slot's row) tested with the scalar test's arithmetic, lane
// by lane (x_i - x_j, then squared_distance, then !(rsq >= (R_i + R_j)^2)); the contacts and
// the just opened slots appended in slot order, four lanes stored at once and the counts advanced
// by the lanes kept. Returns the slots done, a multiple of four; the caller tests the rest.
// Why: the scalar test took about 40 instructions and 18 cycles a slot on an AVX2 machine, a
// quarter of a 1-thread run (perf/README.md).
template <bool Friction>
inline int contact_tests_in_lanes(const double* x, const double* radius, const int* partners, const int* row_of,
                                  std::uint8_t* touching, const int s0, const int n, int* contact, int& n_contacts,
                                  int* opened, int& n_opened) {
  using P = Pack<double, 4>;
  auto kept_lanes = [](int m) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(lane_tables.order[m])); };
  int nc = n_contacts, no = n_opened;
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    const int* j = partners + k;
    const int* i = row_of + k;
    const Vec3T<P> del = row_difference_columns(x, i, j);
    const __m256d rsq = (__m256d)squared_distance(del.x, del.y, del.z).v;
    const __m256d radsum = _mm256_add_pd(_mm256_setr_pd(radius[i[0]], radius[i[1]], radius[i[2]], radius[i[3]]),
                                         _mm256_setr_pd(radius[j[0]], radius[j[1]], radius[j[2]], radius[j[3]]));
    // (not >=, unordered true: a NaN counts as a contact, as in the scalar test)
    const int in_contact = _mm256_movemask_pd(_mm256_cmp_pd(rsq, _mm256_mul_pd(radsum, radsum), _CMP_NGE_UQ));
    // (nc <= k: the four lanes stay within the group's slots)
    _mm_storeu_si128(reinterpret_cast<__m128i*>(contact + nc), _mm_add_epi32(_mm_set1_epi32(k), kept_lanes(in_contact)));
    nc += __builtin_popcount(unsigned(in_contact));
    if constexpr (Friction) {
      std::uint32_t flags;
      __builtin_memcpy(&flags, touching + k, 4);
      const int was = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_cvtsi32_si128(int(flags)), _mm_set1_epi8(1))) & 0xf;
      const int opened_now = was & ~in_contact;
      _mm_storeu_si128(reinterpret_cast<__m128i*>(opened + no), _mm_add_epi32(_mm_set1_epi32(s0 + k), kept_lanes(opened_now)));
      no += __builtin_popcount(unsigned(opened_now));
      __builtin_memcpy(touching + k, &lane_tables.bytes[in_contact], 4);
    }
  }
  n_contacts = nc;
  n_opened = no;
  return k;
}

#endif

// a(i) += b, each component rounded to the sum type as its storage would hold it.
template <class Sum, class View>
KOKKOS_FORCEINLINE_FUNCTION void accumulate(const View& a, int i, Vec3T<Sum> b) {
  a(i, 0) = Sum(a(i, 0)) + b.x;
  a(i, 1) = Sum(a(i, 1)) + b.y;
  a(i, 2) = Sum(a(i, 2)) + b.z;
}

// The one contact loop, over the rows of a full or a half list (kernels/NeighborList.hpp).
// Full: row i sums its contacts and stores F_i = m_i g + sum, T_i = sum. Half: F and T hold m g
// and 0 beforehand (StartSums); row i adds its sum to i and each contact's reaction to an owned
// moving partner j. Rows of a half list run slab by slab (operator() with a slab number). The
// list kind is a run-time flag, not a template parameter: it is the same for every row of a
// launch (a branch the processor always predicts), and one instantiation per effect set keeps
// the build time of the many effect combinations where it was.
template <class Fx, class Law, class MemorySpace, class Sink>
struct ContactLoop {
  using R = typename Fx::Real;
  using Sum = typename Fx::Sum;
  // positions and arithmetic in double: the AVX2 forms of the two passes apply (BAGNOLD_AVX2_ROWS)
  static constexpr bool double_rows = std::is_same_v<R, double> && std::is_same_v<typename Fx::Position, double>;
  Law law;
  typename Particles<MemorySpace>::Vec3View x, v, omega, force, torque;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  Kokkos::View<int*, MemorySpace> offsets, partners, slab_start;
  Kokkos::View<double* [3], MemorySpace> shear;
  Kokkos::View<Touching*, MemorySpace> touching;
  Vec3 gravity;
  double dt;
  bool advance_history;
  Sink sink;
  bool half;
  int n_owned, n_slabs, colour;
  int n_blocks = 0;  // BlockSweep: contiguous blocks of slabs, one per thread
  // BlockSweep: progress(t) counts the sweep steps block t has done; boundary_done(t) marks the
  // boundary after block t swept by that block itself (host memory: a half list runs on the host)
  Kokkos::View<int*, Kokkos::HostSpace, Kokkos::MemoryTraits<Kokkos::Unmanaged>> progress{}, boundary_done{};

  KOKKOS_INLINE_FUNCTION Vec3T<R> weight(int i) const {
    const R mi = R(mass(i));
    return Vec3T<R>{mi * R(gravity.x), mi * R(gravity.y), mi * R(gravity.z)};
  }

  // The contact in slot s between i (its position, velocities, radius and mass given) and j, with
  // branch vector del and rsq = |del|^2: its force on i and torques on i and j, u_t advanced and
  // stored (the caller sets the slot's touching flag), the stress sink fed. Returns whether the
  // force on j is this row's to add (a half list's pair of owned moving grains: j's row does not
  // hold it).
  // (law and dt come as arguments so that a caller can pass copies in registers: the functor's
  // doubles would be reloaded after every store of a double.)
  // (the per-pair bookkeeping both pair() and contacts_in_lanes() do, on values: frozen(j) read
  // once, since a byte may alias any store in between)
  template <class T>
  static KOKKOS_FORCEINLINE_FUNCTION T effective_mass(T mi, T mj, bool frozen_j) {
    return frozen_j ? mi : mi * mj / (mi + mj);
  }
  KOKKOS_FORCEINLINE_FUNCTION bool adds_reaction(int j, bool frozen_j) const { return half && j < n_owned && !frozen_j; }
  // the stress of a pair held in two rows comes half from each
  static KOKKOS_FORCEINLINE_FUNCTION double stress_share(bool frozen_j, bool reaction) {
    return frozen_j || reaction ? 1.0 : 0.5;
  }

  KOKKOS_FORCEINLINE_FUNCTION bool pair(const Law& law_, const double dt_, int s, int j, Vec3 xi, Vec3T<R> vi,
                                        Vec3T<R> wi, R ri, R mi, Vec3T<R> del, R rsq, Vec3T<R>& fij, Vec3T<R>& tij,
                                        Vec3T<R>& tji) const {
    const bool frozen_j = frozen(j);
    const R rj = R(radius(j));
    const R mj = R(mass(j));
    const R meff = effective_mass(mi, mj, frozen_j);
    Vec3T<R> u = Fx::friction ? convert<R>(load(shear, s)) : Vec3T<R>{0, 0, 0};
    contact_force<Fx>(law_, del, rsq, ri, rj, R(4) * ri * rj / (ri + rj), vi - convert<R>(load(v, j)), wi,
                                 Fx::rotation ? convert<R>(load(omega, j)) : Vec3T<R>{0, 0, 0}, meff, R(dt_),
                                 advance_history, u, fij, tij, tji);
    if (Fx::friction) store(shear, s, u);  // (the caller marks the slot touching)
    const bool reaction = adds_reaction(j, frozen_j);
    if (Sink::active) sink.contact(xi, convert<double>(del), convert<double>(fij), stress_share(frozen_j, reaction));
    return reaction;
  }

  KOKKOS_INLINE_FUNCTION void row(const int i) const {
    if (frozen(i)) {
      if (!half) {  // a half list's start_sums zeroed it
        store(force, i, Vec3{0.0, 0.0, 0.0});
        store(torque, i, Vec3{0.0, 0.0, 0.0});
      }
      return;
    }
    const Vec3 xi = load(x, i);
    const Vec3T<R> vi = convert<R>(load(v, i));
    const Vec3T<R> wi = Fx::rotation ? convert<R>(load(omega, i)) : Vec3T<R>{0, 0, 0};
    const R ri = R(radius(i));
    const R mi = R(mass(i));
    Vec3T<Sum> fi{0, 0, 0};
    Vec3T<Sum> ti{0, 0, 0};
    // One pass, a branch per slot on the contact test: a device thread's row, a full list's on
    // the host, and a half list's row too long for rows_in_two_passes' groups.
    for (int s = offsets(i); s < offsets(i + 1); ++s) {
      const int j = partners(s);
      const Vec3T<R> del = branch<Fx>(xi, load(x, j));
      const R rsq = squared_distance(del.x, del.y, del.z);  // (as rows_in_two_passes' test rounds it)
      const R rj = R(radius(j));
      const R radsum = ri + rj;
      if (rsq >= radsum * radsum) {
        if (Fx::friction && touching(s) == Touching::yes) {  // contact just opened
          store(shear, s, Vec3{0.0, 0.0, 0.0});
          touching(s) = Touching::no;
        }
        continue;
      }
      Vec3T<R> fij, tij, tji;
      const bool reaction = pair(law, dt, s, j, xi, vi, wi, ri, mi, del, rsq, fij, tij, tji);
      if (Fx::friction) touching(s) = Touching::yes;  // (rows_in_two_passes marks every slot in its first pass)
      fi += convert<Sum>(fij);
      ti += convert<Sum>(tij);
      if (reaction) {
        accumulate(force, j, -convert<Sum>(fij));
        if (Fx::rotation) accumulate(torque, j, convert<Sum>(tji));
      }
    }
    if (half) {
      // (the sums stay in the Sum type: a mixed run's half-kick rounds them to float as it reads)
      accumulate(force, i, fi);
      if (Fx::rotation) accumulate(torque, i, ti);
    } else {
      // rounded to the mode's type as it is stored (the half-kick reads it in that type)
      store(force, i, convert<R>(fi + convert<Sum>(weight(i))));
      store(torque, i, convert<R>(ti));
    }
  }

  KOKKOS_INLINE_FUNCTION void operator()(const int i) const { row(i); }  // full list: one row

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
    contact_force<Fx, true>(law_, del, rsq, ri, rj, P(4) * ri * rj / (ri + rj), vij, wi, wj, meff, P(R(dt_)),
                            advance_history, u, fij, tij, tji);
    for (int b = 0; b < used; ++b) {
      const int i = own[b], j = other[b];
      if constexpr (Fx::friction) store(shear, slot[b], lane(u, b));  // (pass 1 marked the slot touching)
      const Vec3T<R> f = lane(fij, b);
      const bool reaction = adds_reaction(j, frozen_other[b]);
      if (Sink::active)
        sink.contact(load(x, i), convert<double>(lane(del, b)), convert<double>(f), stress_share(frozen_other[b], reaction));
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
          k = contact_tests_in_lanes<Fx::friction>(x.data(), radius.data(), partners.data() + s0, row_of,
                                                   Fx::friction ? reinterpret_cast<std::uint8_t*>(touching.data()) + s0 : nullptr, s0, n,
                                                   contact, n_contacts, opened, n_opened);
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
      for (int m = 0; m < n_opened; ++m) store(shear, opened[m], Vec3{0.0, 0.0, 0.0});
      // what pass 2 reads of each contact and pass 1 did not (u_t, v_j, w_j), asked for ahead:
      // u_t's slots lie sparse (one slot in seven is a contact) and missed the cache
      for (int m = 0; m < n_contacts; ++m) {
        const int s = s0 + contact[m], j = partners(s);
        if constexpr (Fx::friction) prefetch(&shear(s, 0));
        prefetch(&v(j, 0));
        if constexpr (Fx::rotation) prefetch(&omega(j, 0));
      }

      for (int m = 0; m < n_contacts; m += lanes_of<R>) contacts_in_lanes(law_, dt_, s0, row_of, contact + m, n_contacts - m);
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

  // a half list's sums begin at F = m g and T = 0 (zero for a frozen grain)
  KOKKOS_FORCEINLINE_FUNCTION void start_sums(const int i) const {
    store(force, i, frozen(i) ? Vec3{0.0, 0.0, 0.0} : convert<double>(convert<Sum>(weight(i))));
    store(torque, i, Vec3{0.0, 0.0, 0.0});
  }
  struct StartSums {};
  KOKKOS_INLINE_FUNCTION void operator()(StartSums, const int i) const { start_sums(i); }
};

}  // namespace detail

// F_i = m_i g + sum_j F_ij and tau_i = sum_j tau_ij for every owned particle; frozen ones get zero.
// A StressSink (on sampling steps of a scene that asks for stress) also receives each contact's
// branch vector and force: half of it from each row of a pair that two rows hold, all of it
// otherwise. The default NoStress costs nothing. A half list needs a host backend (Simulation
// refuses it elsewhere): its three colours run one after another.
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoStress>
void compute_contact_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace>& p,
                            const NeighborList<MemorySpace>& list, Vec3 gravity, double dt,
                            bool advance_history, const Sink& sink = Sink{}) {
  using Loop = detail::ContactLoop<Fx, Law, MemorySpace, Sink>;
  Loop loop{law, p.x, p.v, p.omega, p.force, p.torque, p.radius, p.mass, p.frozen, list.offsets, list.partners,
            list.slab_start, list.shear, list.touching, gravity, dt, advance_history, sink, list.half, p.n_owned,
            list.n_slabs, 0};
  constexpr bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible;
  if constexpr (host) {
    if (list.half) {
      if (ExecSpace::concurrency() == 1 && list.n_slabs > 0) {
        Kokkos::parallel_for("ContactForces::compute_half",
                             Kokkos::RangePolicy<ExecSpace, typename Loop::OneSweep>(space, 0, 1), loop);
        return;
      }
      // one block of at least 6 slabs per thread where the box has that many (Loop::BlockSweep,
      // which starts the sums itself)
      const int blocks = ExecSpace::concurrency() < list.n_slabs / 6 ? ExecSpace::concurrency() : list.n_slabs / 6;
      if (blocks < 2)
        Kokkos::parallel_for("ContactForces::start_sums",
                             Kokkos::RangePolicy<ExecSpace, typename Loop::StartSums>(space, 0, p.n_owned), loop);
      if (blocks >= 2) {
        loop.n_blocks = blocks;
        std::vector<int> flags(2 * blocks, 0);  // (the host's own memory: a half list runs on the host)
        loop.progress = decltype(loop.progress)(flags.data(), blocks);
        loop.boundary_done = decltype(loop.boundary_done)(flags.data() + blocks, blocks);
        Kokkos::parallel_for("ContactForces::compute_half",
                             Kokkos::RangePolicy<ExecSpace, typename Loop::BlockSweep>(space, 0, blocks), loop);
        space.fence();
        bool all_done = true;
        for (int t = 0; t + 1 < blocks; ++t) all_done = all_done && loop.boundary_done(t);
        if (!all_done)
          Kokkos::parallel_for("ContactForces::compute_half",
                               Kokkos::RangePolicy<ExecSpace, typename Loop::BoundaryAfter>(space, 0, blocks - 1), loop);
        return;
      }
      const int slabs = list.n_slabs > 0 ? list.n_slabs : 1;
      for (int colour = 0; colour < 3 && colour < slabs; ++colour) {
        loop.colour = colour;
        Kokkos::parallel_for("ContactForces::compute_half",
                             Kokkos::RangePolicy<ExecSpace, typename Loop::Slab>(space, 0, (slabs - colour + 2) / 3), loop);
      }
      return;
    }
  }
  loop.half = false;  // (a half list never reaches a device backend: Simulation refuses it)
  Kokkos::parallel_for("ContactForces::compute", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), loop);
}

// A flat frictional wall at z = wall_z under every owned grain: the same contact law and effects
// against a partner that never moves, with the lever arm R_i (the paper's r_ij/2 is R only for
// two equal grains) and u_t kept per grain. Runs after compute_contact_forces and adds to it.
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoStress>
void add_wall_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace>& p, double wall_z,
                     double dt, bool advance_history, const Sink& sink = Sink{}) {
  using WallFx = Effects<Fx::dim, Fx::friction, Fx::rotation, Fx::tangential_damping, LeverArm::Radius, Fx::update,
                         Fx::truncate, Fx::precision>;
  const auto x = p.x;
  const auto v = p.v;
  const auto omega = p.omega;
  const auto force = p.force;
  const auto torque = p.torque;
  const auto radius = p.radius;
  const auto mass = p.mass;
  const auto frozen = p.frozen;
  const auto shear = p.wall_shear;
  Kokkos::parallel_for(
      "WallForces::compute", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), KOKKOS_LAMBDA(const int i) {
        using R = typename Fx::Real;
        if (frozen(i)) return;
        const R ri = R(radius(i));
        // a grain that got below the wall is still pushed up, along +z
        const R above = R(typename Fx::Position(x(i, 2)) - typename Fx::Position(wall_z));
        const R dz = above > R(1e-9) * ri ? above : R(1e-9) * ri;
        if (dz >= ri) {
          if (WallFx::friction) store(shear, i, Vec3{0.0, 0.0, 0.0});  // contact open
          return;
        }
        Vec3T<R> u = WallFx::friction ? convert<R>(load(shear, i)) : Vec3T<R>{0, 0, 0};
        Vec3T<R> f, t, t_wall;
        contact_force<WallFx>(law, Vec3T<R>{0, 0, dz}, dz * dz, ri, R(0), R(4) * ri, convert<R>(load(v, i)),
                              WallFx::rotation ? convert<R>(load(omega, i)) : Vec3T<R>{0, 0, 0}, Vec3T<R>{0, 0, 0},
                              R(mass(i)), R(dt), advance_history, u, f, t, t_wall);
        if (WallFx::friction) store(shear, i, u);
        if (Sink::active) sink.contact(load(x, i), Vec3{0.0, 0.0, double(dz)}, convert<double>(f), 1.0);
        store(force, i, convert<R>(convert<R>(load(force, i)) + f));
        if (WallFx::rotation) store(torque, i, convert<R>(convert<R>(load(torque, i)) + t));
      });
}

}  // namespace bagnold
