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

  KOKKOS_INLINE_FUNCTION void operator()(HalfKick, const int i) const {
    if (frozen(i)) return;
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
  KOKKOS_INLINE_FUNCTION void operator()(Drift, const int i, double& moved2) const {
    if (frozen(i)) return;
    x(i, 0) = X(x(i, 0)) + X(dt) * X(v(i, 0));
    if constexpr (Dim == 3) x(i, 1) = X(x(i, 1)) + X(dt) * X(v(i, 1));
    x(i, 2) = X(x(i, 2)) + X(dt) * X(v(i, 2));
    const double d0 = x(i, 0) - x_at_build(i, 0), d1 = x(i, 1) - x_at_build(i, 1), d2 = x(i, 2) - x_at_build(i, 2);
    double r2 = d0 * d0 + d1 * d1 + d2 * d2;
    if (!(r2 == r2)) r2 = 1e300;
    moved2 = r2 > moved2 ? r2 : moved2;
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
};

}  // namespace bagnold
