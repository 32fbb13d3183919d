#pragma once
// Velocity-Verlet for translation and rotation (LAMMPS fix nve/sphere arithmetic): a functor
// with one tag per phase. Frozen particles never move. In 2D only x, z and the spin about y move.
// Velocities and spins are advanced in the precision's Real, positions in its Position type
// (kernels/Precision.hpp); in double precision this is exactly LAMMPS's arithmetic.
#include "Particles.hpp"
#include "Precision.hpp"

namespace bagnold {

template <int Dim, bool Rotation, class MemorySpace, Precision P = Precision::Double>
struct VelocityVerlet {
  using R = typename PrecisionTraits<P>::Real;
  using X = typename PrecisionTraits<P>::Position;
  struct HalfKick {};
  struct Drift {};
  struct KickKickDrift {};

  typename Particles<MemorySpace>::Vec3View x, v, omega, force, torque, x_at_build;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  double dt = 0;
  double half_dt = 0;
  double half_dt_over_inertia_factor = 0;  // I = inertia_factor m R^2 (2/5 for spheres)

  VelocityVerlet(const Particles<MemorySpace>& p, double dt_, double inertia_factor)
      : x(p.x), v(p.v), omega(p.omega), force(p.force), torque(p.torque), x_at_build(p.x_at_build), radius(p.radius),
        mass(p.mass), frozen(p.frozen), dt(dt_), half_dt(0.5 * dt_),
        half_dt_over_inertia_factor(0.5 * dt_ / inertia_factor) {}

  KOKKOS_INLINE_FUNCTION void kick(const int i) const {
    const R dtfm = R(half_dt) / R(mass(i));
    v(i, 0) = R(v(i, 0)) + dtfm * R(force(i, 0));
    if constexpr (Dim == 3) v(i, 1) = R(v(i, 1)) + dtfm * R(force(i, 1));
    v(i, 2) = R(v(i, 2)) + dtfm * R(force(i, 2));
    if constexpr (Rotation) {
      const R dtirotate = R(half_dt_over_inertia_factor) / (R(radius(i)) * R(radius(i)) * R(mass(i)));
      if constexpr (Dim == 3) omega(i, 0) = R(omega(i, 0)) + dtirotate * R(torque(i, 0));
      omega(i, 1) = R(omega(i, 1)) + dtirotate * R(torque(i, 1));
      if constexpr (Dim == 3) omega(i, 2) = R(omega(i, 2)) + dtirotate * R(torque(i, 2));
    }
  }

  // The drift also measures how far each grain has come since the last neighbor build (the skin
  // check), while x is in hand: one pass instead of two. A NaN position must not hide from the
  // maximum, so it counts as 1e300 (Simulation::step then stops on it).
  KOKKOS_INLINE_FUNCTION void move(const int i, double& moved2) const {
    x(i, 0) = X(x(i, 0)) + X(dt) * X(v(i, 0));
    if constexpr (Dim == 3) x(i, 1) = X(x(i, 1)) + X(dt) * X(v(i, 1));
    x(i, 2) = X(x(i, 2)) + X(dt) * X(v(i, 2));
    const double d0 = x(i, 0) - x_at_build(i, 0), d1 = x(i, 1) - x_at_build(i, 1), d2 = x(i, 2) - x_at_build(i, 2);
    double r2 = d0 * d0 + d1 * d1 + d2 * d2;
    if (!(r2 == r2)) r2 = 1e300;
    moved2 = r2 > moved2 ? r2 : moved2;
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
    Kokkos::parallel_for("VelocityVerlet::half_kick", Kokkos::RangePolicy<ExecSpace, HalfKick>(space, 0, n_owned), *this);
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
  // two factors and the running maximum in registers. Called per grain, the kernel reloaded
  // dt from the functor after every store (a double store may alias a double member), divided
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
    for (int i = first; i < last; ++i) {
      if (frozen(i)) continue;
      // each half-kick stores v as a double and the next reads it back: exact for either R
      const R dtfm = kick_dt / R(mass(i));
      double vi[3] = {0, 0, 0};
      for (int d = 0; d < 3; ++d) {
        if (Dim == 2 && d == 1) continue;  // (2D: x, z and the spin about y move)
        const R f = R(force(i, d));
        const double once = R(v(i, d)) + dtfm * f;
        vi[d] = R(once) + dtfm * f;
        v(i, d) = vi[d];
      }
      if constexpr (Rotation) {
        const R dtirotate = kick_dt_rot / (R(radius(i)) * R(radius(i)) * R(mass(i)));
        for (int d = 0; d < 3; ++d) {
          if (Dim == 2 && d != 1) continue;
          const R t = R(torque(i, d));
          const double once = R(omega(i, d)) + dtirotate * t;
          omega(i, d) = R(once) + dtirotate * t;
        }
      }
      for (int d = 0; d < 3; ++d)
        if (Dim == 3 || d != 1) x(i, d) = X(x(i, d)) + drift_dt * X(vi[d]);
      const double d0 = x(i, 0) - x_at_build(i, 0), d1 = x(i, 1) - x_at_build(i, 1), d2 = x(i, 2) - x_at_build(i, 2);
      double r2 = d0 * d0 + d1 * d1 + d2 * d2;
      if (!(r2 == r2)) r2 = 1e300;
      largest = r2 > largest ? r2 : largest;
    }
    moved2 = largest;
  }

  // the last step's closing half-kick, then half_kick and drift: returns what drift returns
  template <class ExecSpace>
  double kick_kick_drift(const ExecSpace& space, int n_owned) const {
    double moved2 = 0;
    if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible) {
      VelocityVerlet blocks = *this;
      blocks.n_grains = n_owned;
      Kokkos::parallel_reduce("VelocityVerlet::kick_kick_drift",
                              Kokkos::RangePolicy<ExecSpace, KickKickDriftBlock>(space, 0, (n_owned + block - 1) / block),
                              blocks, Kokkos::Max<double>(moved2));
    } else {
      Kokkos::parallel_reduce("VelocityVerlet::kick_kick_drift", Kokkos::RangePolicy<ExecSpace, KickKickDrift>(space, 0, n_owned),
                              *this, Kokkos::Max<double>(moved2));
    }
    return moved2;
  }
};

}  // namespace bagnold
