#pragma once
// Velocity-Verlet for translation and rotation (LAMMPS fix nve/sphere arithmetic): a functor
// with one tag per phase. Frozen particles never move. In 2D only x, z and the spin about y move.
#include "Particles.hpp"

namespace bagnold {

template <int Dim, bool Rotation, class MemorySpace>
struct VelocityVerlet {
  struct HalfKick {};
  struct Drift {};

  typename Particles<MemorySpace>::Vec3View x, v, omega, force, torque;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  double dt = 0;
  double half_dt = 0;
  double half_dt_over_inertia_factor = 0;  // I = inertia_factor m R^2 (2/5 for spheres)

  VelocityVerlet(const Particles<MemorySpace>& p, double dt_, double inertia_factor)
      : x(p.x), v(p.v), omega(p.omega), force(p.force), torque(p.torque), radius(p.radius),
        mass(p.mass), frozen(p.frozen), dt(dt_), half_dt(0.5 * dt_),
        half_dt_over_inertia_factor(0.5 * dt_ / inertia_factor) {}

  KOKKOS_INLINE_FUNCTION void operator()(HalfKick, const int i) const {
    if (frozen(i)) return;
    const double dtfm = half_dt / mass(i);
    v(i, 0) += dtfm * force(i, 0);
    if constexpr (Dim == 3) v(i, 1) += dtfm * force(i, 1);
    v(i, 2) += dtfm * force(i, 2);
    if constexpr (Rotation) {
      const double dtirotate = half_dt_over_inertia_factor / (radius(i) * radius(i) * mass(i));
      if constexpr (Dim == 3) omega(i, 0) += dtirotate * torque(i, 0);
      omega(i, 1) += dtirotate * torque(i, 1);
      if constexpr (Dim == 3) omega(i, 2) += dtirotate * torque(i, 2);
    }
  }

  KOKKOS_INLINE_FUNCTION void operator()(Drift, const int i) const {
    if (frozen(i)) return;
    x(i, 0) += dt * v(i, 0);
    if constexpr (Dim == 3) x(i, 1) += dt * v(i, 1);
    x(i, 2) += dt * v(i, 2);
  }

  template <class ExecSpace>
  void half_kick(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("VelocityVerlet::half_kick", Kokkos::RangePolicy<ExecSpace, HalfKick>(space, 0, n_owned), *this);
  }
  template <class ExecSpace>
  void drift(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("VelocityVerlet::drift", Kokkos::RangePolicy<ExecSpace, Drift>(space, 0, n_owned), *this);
  }
};

}  // namespace bagnold
