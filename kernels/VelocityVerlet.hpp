#pragma once
// Velocity-Verlet for translation and rotation (LAMMPS fix nve/sphere arithmetic): a functor
// with one tag per phase. Frozen particles never move. In 2D only x, z and the spin about y move.
// Velocities and spins are advanced in the precision's Real, positions in its Position type
// (kernels/Precision.hpp); in double precision this is exactly LAMMPS's arithmetic.
#include "Pack.hpp"
#include "IntegratorViews.hpp"
#include "SkinFrame.hpp"

namespace bagnold {

template <int Dim, bool Rotation, class MemorySpace, Precision P = Precision::Double>
struct VelocityVerlet : IntegratorViews<MemorySpace, P> {
  BAGNOLD_INTEGRATOR_VIEWS(MemorySpace, P);
  struct HalfKick {};  // the phases' tags
  struct Drift {};
  struct KickKickDrift {};

  typename Grains::PositionView x_at_build;  // the skin check's reference positions
  double half_dt = 0;
  double half_dt_over_inertia_factor = 0;  // I = inertia_factor m R^2 (2/5 for spheres)
  FlowShift shift;                         // the skin check's frame (kernels/SkinFrame.hpp); zero: LAMMPS's check

  VelocityVerlet(const Grains& p, double dt_, double inertia_factor, FlowShift shift_ = FlowShift{})
      : Views(p, dt_),
        x_at_build(p.x_at_build),
        half_dt(0.5 * dt_),
        half_dt_over_inertia_factor(0.5 * dt_ / inertia_factor),
        shift(shift_) {}

  // The arithmetic of one grain, shared by the per-grain operators and the host's block pass.
  // The step's constants come as arguments and values in and out as numbers, so that a caller
  // can keep them in registers: read back from the Views or the functor, they are reloaded
  // after every store of a double (which may alias any double).
  KOKKOS_FORCEINLINE_FUNCTION R kick_factor(const int i, const R kick_dt) const { return kick_dt / R(mass(i)); }
  KOKKOS_FORCEINLINE_FUNCTION R spin_factor(const int i, const R kick_dt_rot) const {
    return kick_dt_rot / (R(radius(i)) * R(radius(i)) * R(mass(i)));
  }
  // a velocity or spin component after a half-kick, in R (and stored in R: a second kick reads
  // back exactly what the first stored)
  // (mul_add: the per-grain form and the host's pass over packs round alike)
  KOKKOS_FORCEINLINE_FUNCTION static double kicked(const double v, const R factor, const R f) {
    return mul_add(factor, f, R(v));
  }
  KOKKOS_FORCEINLINE_FUNCTION static double drifted(const double x, const X drift_dt, const double v) {
    return mul_add(drift_dt, X(v), X(x));
  }
  // The skin check while x is in hand (one pass instead of two): the largest squared distance
  // from the last neighbor build, less the mean flow's shift (kernels/SkinFrame.hpp; zero for
  // LAMMPS's check). A NaN position must not hide from the maximum, so it counts as 1e300
  // (Simulation::step then stops on it).
  KOKKOS_FORCEINLINE_FUNCTION void note_displacement(const int i, const double xi[3], double& moved2) const {
    const double zb = x_at_build(i, 2);
    double r2 = squared_in_frame(xi[0] - x_at_build(i, 0), xi[1] - x_at_build(i, 1), xi[2] - zb, zb, shift);
    if (!(r2 == r2)) r2 = 1e300;
    moved2 = r2 > moved2 ? r2 : moved2;
  }

  KOKKOS_INLINE_FUNCTION void kick(const int i) const {
    const R dtfm = kick_factor(i, R(half_dt));
    for (int d = 0; d < 3; ++d)
      if (Dim == 3 || d != 1) v(i, d) = kicked(v(i, d), dtfm, R(force(i, d)));  // (2D: x, z and the spin about y move)
    if constexpr (Rotation) {
      const R dtirotate = spin_factor(i, R(half_dt_over_inertia_factor));
      for (int d = 0; d < 3; ++d)
        if (Dim == 3 || d == 1) omega(i, d) = kicked(omega(i, d), dtirotate, R(torque(i, d)));
    }
  }

  KOKKOS_INLINE_FUNCTION void move(const int i, double& moved2) const {
    const X drift_dt = X(dt);
    double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
    for (int d = 0; d < 3; ++d)
      if (Dim == 3 || d != 1) x(i, d) = xi[d] = drifted(xi[d], drift_dt, v(i, d));
    note_displacement(i, xi, moved2);
  }

  KOKKOS_INLINE_FUNCTION void operator()(HalfKick, const int i) const {
    if (!frozen(i)) kick(i);
  }
  KOKKOS_INLINE_FUNCTION void operator()(Drift, const int i, double& moved2) const {
    if (!frozen(i)) move(i, moved2);
  }
  // The closing half-kick of the last step, this step's opening one (the same forces) and the
  // drift, in one pass over the grains instead of three: the same arithmetic in the same order.
  KOKKOS_INLINE_FUNCTION void operator()(KickKickDrift, const int i, double& moved2) const {
    if (frozen(i)) return;
    kick(i);
    kick(i);
    move(i, moved2);
  }

  template <class ExecSpace>
  void half_kick(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("VelocityVerlet::half_kick", Kokkos::RangePolicy<ExecSpace, HalfKick>(space, 0, n_owned),
                         *this);
  }
  // x += dt v; returns the largest squared displacement of a moving grain since the last build
  template <class ExecSpace>
  double drift(const ExecSpace& space, int n_owned) const {
    double moved2 = 0;
    Kokkos::parallel_reduce("VelocityVerlet::drift", Kokkos::RangePolicy<ExecSpace, Drift>(space, 0, n_owned), *this,
                            Kokkos::Max<double>(moved2));
    return moved2;
  }
  // Host backends: the same pass over a block of grains with the step's constants, each grain's
  // two factors and the running maximum in locals. Called per grain, the kernel reloaded dt
  // from the functor after every store (a double store may alias a double member), divided
  // four times instead of twice, and kept the maximum in memory.
  struct KickKickDriftBlock {};
  static constexpr int block = 256;
  int n_grains = 0;  // of the call (the block operator's range)

  void operator()(KickKickDriftBlock, const int b, double& moved2) const {
    const int first = b * block;
    const int last = first + block < n_grains ? first + block : n_grains;
    const R kick_dt = R(half_dt), kick_dt_rot = R(half_dt_over_inertia_factor);
    const X drift_dt = X(dt);
    double largest = moved2;
    int i = first;
#if BAGNOLD_HOST_PACKS
    if (x.stride_0() == 3 && v.stride_0() == 3 && omega.stride_0() == 3 && force.stride_0() == 3 &&
        torque.stride_0() == 3 && x_at_build.stride_0() == 3)
      i = kick_kick_drift_in_lanes(first, last, kick_dt, kick_dt_rot, drift_dt, largest);
#endif
    for (; i < last; ++i) {  // (the grains the packs leave)
      if (frozen(i)) continue;
      const R dtfm = kick_factor(i, kick_dt);
      double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
      for (int d = 0; d < 3; ++d) {
        if (Dim == 2 && d == 1) continue;  // (2D: x, z and the spin about y move)
        const R f = R(force(i, d));
        const double vi = kicked(kicked(v(i, d), dtfm, f), dtfm, f);
        v(i, d) = vi;
        x(i, d) = xi[d] = drifted(xi[d], drift_dt, vi);
      }
      if constexpr (Rotation) {
        const R dtirotate = spin_factor(i, kick_dt_rot);
        for (int d = 0; d < 3; ++d) {
          if (Dim == 2 && d != 1) continue;
          const R t = R(torque(i, d));
          omega(i, d) = kicked(kicked(omega(i, d), dtirotate, t), dtirotate, t);
        }
      }
      note_displacement(i, xi, largest);
    }
    moved2 = largest;
  }

#if BAGNOLD_HOST_PACKS
  // The block pass on W grains at a time (a register's lanes of the widest stored type), for as many whole packs as
  // [first, last) holds (returns where it stopped). The 3W components of x, v, ω, F and τ that W grains hold lie side
  // by side (rows of 3), so they are read and written as three packs each, in storage order; each grain's two factors
  // are spread over its three lanes. Frozen grains and, in 2D, the components that do not move keep their values by a
  // select. The arithmetic is the per-grain one lane by lane (mul_add fixes the roundings), so the bits are those of
  // the grain-by-grain pass: the division per grain, not the loads, was what that pass waited on (perf/README.md).
  int kick_kick_drift_in_lanes(const int first, const int last, const R kick_dt, const R kick_dt_rot, const X drift_dt,
                               double& largest) const {
    using S = typename PrecisionTraits<P>::Sum;
    // grains per pack: the lanes of the widest stored type (float storage packs twice as many)
    constexpr int W = lanes_of<double>;
    using PD = Pack<double, W>;
    using PR = Pack<R, W>;
    using PX = Pack<X, W>;
    using Mask = typename PD::Mask;
    X* const xp = x.data();
    R* const vp = v.data();
    R* const wp = omega.data();
    const S* const fp = force.data();
    const S* const tp = torque.data();
    const X* const bp = x_at_build.data();
    const double* const mp = mass.data();
    const double* const rp = radius.data();
    const std::uint8_t* const zp = frozen.data();
    PD most = PD(largest);
    int i = first;
    for (; i + W <= last; i += W) {
      Mask moving;  // per grain
      for (int g = 0; g < W; ++g) moving[g] = zp[i + g] ? 0 : -1;
      const PR m = convert_lanes<R>(load_lanes<W>(mp + i)), r = convert_lanes<R>(load_lanes<W>(rp + i));
      const PR dtfm = PR(kick_dt) / m;                     // kick_factor, lane by lane
      const PR dtirotate = PR(kick_dt_rot) / (r * r * m);  // spin_factor
      PD moved[3];                                         // x - x_at_build, in storage order
      PD built[3];                                         // x_at_build, in storage order
      for (int p = 0; p < 3; ++p) {
        const int at = 3 * i + W * p;  // component k of pack p is component (W p + k) % 3 of grain (W p + k) / 3
        PR factor, spin_factor;
        Mask moves, spins;
        for (int k = 0; k < W; ++k) {
          const int g = (W * p + k) / 3, d = (W * p + k) % 3;
          factor.v[k] = dtfm.v[g];
          spin_factor.v[k] = dtirotate.v[g];
          moves[k] = (Dim == 3 || d != 1) ? moving[g] : 0;
          spins[k] = (Dim == 3 || d == 1) ? moving[g] : 0;
        }
        const PD v_old = convert_lanes<double>(load_lanes<W>(vp + at));
        const PD x_old = convert_lanes<double>(load_lanes<W>(xp + at));
        const PR f = convert_lanes<R>(load_lanes<W>(fp + at));
        // two kicks (a float stored as double reads back the same float)
        const PD v_new = convert_lanes<double>(mul_add(factor, f, mul_add(factor, f, convert_lanes<R>(v_old))));
        const PD x_new = convert_lanes<double>(mul_add(PX(drift_dt), convert_lanes<X>(v_new), convert_lanes<X>(x_old)));
        const PD v_kept = PD::of(moves ? v_new.v : v_old.v), x_kept = PD::of(moves ? x_new.v : x_old.v);
        store_lanes(vp + at, convert_lanes<R>(v_kept));  // (exact: each lane holds a value of the stored type)
        store_lanes(xp + at, convert_lanes<X>(x_kept));
        built[p] = convert_lanes<double>(load_lanes<W>(bp + at));
        moved[p] = x_kept - built[p];
        if constexpr (Rotation) {
          const PD w_old = convert_lanes<double>(load_lanes<W>(wp + at));
          const PR t = convert_lanes<R>(load_lanes<W>(tp + at));
          const PD w_new =
              convert_lanes<double>(mul_add(spin_factor, t, mul_add(spin_factor, t, convert_lanes<R>(w_old))));
          store_lanes(wp + at, convert_lanes<R>(PD::of(spins ? w_new.v : w_old.v)));
        }
      }
      // note_displacement per grain: its three components gathered from the packs
      PD d[3] = {PD(0.0), PD(0.0), PD(0.0)};  // (every lane is set below; the compiler cannot tell)
      PD zb = PD(0.0);
      for (int g = 0; g < W; ++g) {
        for (int c = 0; c < 3; ++c) d[c].v[g] = moved[(3 * g + c) / W].v[(3 * g + c) % W];
        zb.v[g] = built[(3 * g + 2) / W].v[(3 * g + 2) % W];
      }
      PD r2 = squared_in_frame(d[0], d[1], d[2], zb, shift);
      r2.v = r2.v == r2.v ? r2.v : PD(1e300).v;  // a NaN must not hide from the maximum
      r2.v = moving ? r2.v : PD(0.0).v;
      most.v = r2.v > most.v ? r2.v : most.v;
    }
    for (int g = 0; g < W; ++g) largest = most.v[g] > largest ? most.v[g] : largest;
    return i;
  }
#endif

  // the last step's closing half-kick, then half_kick and drift: returns what drift returns
  template <class ExecSpace>
  double kick_kick_drift(const ExecSpace& space, int n_owned) const {
    double moved2 = 0;
    if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible) {
      VelocityVerlet blocks = *this;
      blocks.n_grains = n_owned;
      Kokkos::parallel_reduce(
          "VelocityVerlet::kick_kick_drift",
          Kokkos::RangePolicy<ExecSpace, KickKickDriftBlock>(space, 0, (n_owned + block - 1) / block), blocks,
          Kokkos::Max<double>(moved2));
    } else {
      Kokkos::parallel_reduce("VelocityVerlet::kick_kick_drift",
                              Kokkos::RangePolicy<ExecSpace, KickKickDrift>(space, 0, n_owned), *this,
                              Kokkos::Max<double>(moved2));
    }
    return moved2;
  }
};

}  // namespace bagnold
