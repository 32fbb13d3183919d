#pragma once
// The portable contact loop: one row per owned grain (a device thread's, or the host's for a
// full list), neighbor access, contact history and accumulation for any contact law
// (ContactLaws.hpp) and any compile-time set of effects; no atomics. The flat wall's contacts
// go through the same law. The host's half-list schedule builds on it (host/HalfListSweep.hpp).
#include <cstdint>

#include "ContactLaws.hpp"
#include "ContactSink.hpp"
#include "Effects.hpp"
#include "NeighborList.hpp"
#include "Pack.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// The branch vector x_i - x_j in the run's arithmetic: formed in double and then rounded (relative
// coordinates: double and mixed), or from positions rounded as float storage would hold them.
template <class Fx>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<typename Fx::Real> branch(Vec3 xi, Vec3 xj) {
  using R = typename Fx::Real;
  using P = typename Fx::Position;
  return convert<R>(convert<P>(xi) - convert<P>(xj));
}

namespace detail {

// a(i) += b, each component rounded to the sum type as its storage would hold it.
template <class Sum, class View>
KOKKOS_FORCEINLINE_FUNCTION void accumulate(const View& a, int i, Vec3T<Sum> b) {
  a(i, 0) = Sum(a(i, 0)) + b.x;
  a(i, 1) = Sum(a(i, 1)) + b.y;
  a(i, 2) = Sum(a(i, 2)) + b.z;
}

// The one contact loop, over the rows of a full or a half list (kernels/NeighborList.hpp).
// Full: row i sums its contacts and stores F_i = m_i g + sum, T_i = sum. Half: F and T hold m g
// and 0 beforehand (start_sums); row i adds its sum to i and each contact's reaction to an owned
// moving partner j. A half list's schedule of rows is the host's (host/HalfListSweep.hpp). The
// list kind is a run-time flag, not a template parameter: it is the same for every row of a
// launch (a branch the processor always predicts), and one instantiation per effect set keeps
// the build time of the many effect combinations where it was.
template <class Fx, class Law, class MemorySpace, class Sink>
struct ContactLoop {
  using R = typename Fx::Real;
  using Sum = typename Fx::Sum;
  Law law;
  using Grains = Particles<MemorySpace, Fx::precision>;  // the Views' stored types
  typename Grains::PositionView x;
  typename Grains::RealView v, omega;
  typename Grains::SumView force, torque;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  Kokkos::View<int*, MemorySpace> offsets, partners;
  typename NeighborList<MemorySpace, Fx::precision>::ShearView shear;
  Kokkos::View<Touching*, MemorySpace> touching;
  Vec3 gravity;
  double dt;
  bool advance_history;
  Sink sink;
  bool half;
  int n_owned;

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
  KOKKOS_FORCEINLINE_FUNCTION bool adds_reaction(int j, bool frozen_j) const {
    return half && j < n_owned && !frozen_j;
  }
  // the stress of a pair held in two rows comes half from each
  static KOKKOS_FORCEINLINE_FUNCTION double stress_share(bool frozen_j, bool reaction) {
    return frozen_j || reaction ? 1.0 : 0.5;
  }

  KOKKOS_FORCEINLINE_FUNCTION bool pair(const Law& law_, const double dt_, int i, int s, int j, Vec3 xi, Vec3T<R> vi,
                                        Vec3T<R> wi, R ri, R mi, Vec3T<R> del, R rsq, Vec3T<R>& fij, Vec3T<R>& tij,
                                        Vec3T<R>& tji) const {
    const bool frozen_j = frozen(j);
    const R rj = R(radius(j));
    const R mj = R(mass(j));
    const R meff = effective_mass(mi, mj, frozen_j);
    const Vec3T<R> vij = vi - convert<R>(load(v, j));
    Vec3T<R> u = Fx::friction ? convert<R>(load(shear, s)) : Vec3T<R>{0, 0, 0};
    ContactWork<R> work;  // (booked with a sink only)
    if constexpr (Sink::active) work.overlap_before = overlap_before(del, vij, ri, rj, dt_);
    contact_force<Fx, false, Sink::active>(law_, del, rsq, ri, rj, R(4) * ri * rj / (ri + rj), vij, wi,
                                           Fx::rotation ? convert<R>(load(omega, j)) : Vec3T<R>{0, 0, 0}, meff, R(dt_),
                                           advance_history, u, fij, tij, tji, &work);
    if (Fx::friction) store(shear, s, u);  // (the caller marks the slot touching)
    const bool reaction = adds_reaction(j, frozen_j);
    if constexpr (Sink::active) {
      const double share = stress_share(frozen_j, reaction);
      sink.contact(xi, convert<double>(del), convert<double>(fij), share);
      if (sink.budget) sink.book(i, j, reaction, share, work);
    }
    return reaction;
  }

  // The overlap at the step's start: the drift moved the pair apart by dt (v_i - v_j) exactly.
  static KOKKOS_FORCEINLINE_FUNCTION R overlap_before(Vec3T<R> del, Vec3T<R> vij, R ri, R rj, double dt_) {
    const Vec3T<R> d = del - R(dt_) * vij;
    return ri + rj - square_root(norm2(d));
  }

  // The budget's booking of a contact that opened this step (slot s, its u_t not yet reset).
  KOKKOS_INLINE_FUNCTION void book_opened(int i, int j, int s) const {
    const bool frozen_j = frozen(j);
    const R ri = R(radius(i)), rj = R(radius(j));
    const Vec3T<R> del = branch<Fx>(load(x, i), load(x, j));
    const Vec3T<R> vij = convert<R>(load(v, i)) - convert<R>(load(v, j));
    ContactWork<R> work;
    const R e = law.template opened_energy<Fx>(overlap_before(del, vij, ri, rj, dt), R(4) * ri * rj / (ri + rj),
                                               convert<R>(load(shear, s)));
    work.term[budget::Opened] = e;
    work.term[budget::ElasticBefore] = e;
    const bool reaction = adds_reaction(j, frozen_j);
    sink.book(i, j, reaction, stress_share(frozen_j, reaction), work);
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
          if constexpr (Sink::active)
            if (sink.budget) book_opened(i, j, s);
          store(shear, s, Vec3{0.0, 0.0, 0.0});
          touching(s) = Touching::no;
        }
        continue;
      }
      Vec3T<R> fij, tij, tji;
      const bool reaction = pair(law, dt, i, s, j, xi, vi, wi, ri, mi, del, rsq, fij, tij, tji);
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

  // a half list's sums begin at F = m g and T = 0 (zero for a frozen grain)
  KOKKOS_FORCEINLINE_FUNCTION void start_sums(const int i) const {
    store(force, i, frozen(i) ? Vec3{0.0, 0.0, 0.0} : convert<double>(convert<Sum>(weight(i))));
    store(torque, i, Vec3{0.0, 0.0, 0.0});
  }
};

// The loop over a list's rows for one force evaluation.
template <class Fx, class Law, class MemorySpace, class Sink, Precision P>
ContactLoop<Fx, Law, MemorySpace, Sink> contact_loop(const Law& law, const Particles<MemorySpace, P>& p,
                                                     const NeighborList<MemorySpace, P>& list, Vec3 gravity, double dt,
                                                     bool advance_history, const Sink& sink) {
  static_assert(P == Fx::precision, "the effects' precision is the grains' storage");
  return {law,      p.x,          p.v,           p.omega,    p.force,       p.torque, p.radius, p.mass,
          p.frozen, list.offsets, list.partners, list.shear, list.touching, gravity,  dt,       advance_history,
          sink,     list.half,    p.n_owned};
}

}  // namespace detail

namespace detail {
// The budget's elastic energy of a wall contact that opens this step (a wall contact is open when
// its u_t is zero). A function of its own so that the lambda below first captures law and sink
// outside an if constexpr, which nvcc's extended lambdas require.
template <class WallFx, class Law, class Sink, class R>
KOKKOS_INLINE_FUNCTION void book_opened_wall_contact(const Law& law, const Sink& sink, const int i,
                                                     const R overlap_before, const R ri, const Vec3 shear) {
  if constexpr (Sink::active) {
    if (!sink.budget || (shear.x == 0.0 && shear.y == 0.0 && shear.z == 0.0)) return;
    ContactWork<R> opened;
    opened.term[budget::Opened] = opened.term[budget::ElasticBefore] =
        law.template opened_energy<WallFx>(overlap_before, R(4) * ri, convert<R>(shear));
    sink.book(i, i, false, 1.0, opened);
  } else {
    (void)law, (void)sink, (void)i, (void)overlap_before, (void)ri, (void)shear;
  }
}
}  // namespace detail

// A flat frictional wall at z = wall_z under every owned grain: the same contact law and effects
// against a partner that never moves, with the lever arm R_i (the paper's r_ij/2 is R only for
// two equal grains) and u_t kept per grain. Runs after compute_contact_forces and adds to it.
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoSink, Precision P>
void add_wall_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace, P>& p, double wall_z,
                     double dt, bool advance_history, const Sink& sink = Sink{}) {
  static_assert(P == Fx::precision, "the effects' precision is the grains' storage");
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
        // (the budget's overlap at the step's start: the drift moved the grain by dt v_z)
        [[maybe_unused]] const R overlap_before = ri - (above - R(dt) * R(v(i, 2)));
        if (dz >= ri) {
          if (WallFx::friction) {
            detail::book_opened_wall_contact<WallFx>(law, sink, i, overlap_before, ri, load(shear, i));
            store(shear, i, Vec3{0.0, 0.0, 0.0});  // contact open
          }
          return;
        }
        Vec3T<R> u = WallFx::friction ? convert<R>(load(shear, i)) : Vec3T<R>{0, 0, 0};
        Vec3T<R> f, t, t_wall;
        ContactWork<R> work;
        work.overlap_before = overlap_before;
        contact_force<WallFx, false, Sink::active>(
            law, Vec3T<R>{0, 0, dz}, dz * dz, ri, R(0), R(4) * ri, convert<R>(load(v, i)),
            WallFx::rotation ? convert<R>(load(omega, i)) : Vec3T<R>{0, 0, 0}, Vec3T<R>{0, 0, 0}, R(mass(i)), R(dt),
            advance_history, u, f, t, t_wall, &work);
        if (WallFx::friction) store(shear, i, u);
        if constexpr (Sink::active) {
          sink.contact(load(x, i), Vec3{0.0, 0.0, double(dz)}, convert<double>(f), 1.0);
          if (sink.budget) sink.book(i, i, false, 1.0, work);
        }
        store(force, i, convert<R>(convert<R>(load(force, i)) + f));
        if (WallFx::rotation) store(torque, i, convert<R>(convert<R>(load(torque, i)) + t));
      });
}

}  // namespace bagnold
