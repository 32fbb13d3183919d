#pragma once
// What every integrator's functor holds of the grains: the Views it moves (copied by value into
// the functor, as a device kernel needs) and the time step, with the precision's arithmetic.
#include "Particles.hpp"
#include "Precision.hpp"

namespace bagnold {

template <class MemorySpace, Precision P>
struct IntegratorViews {
  using R = typename PrecisionTraits<P>::Real;      // velocities and spins advance in R
  using X = typename PrecisionTraits<P>::Position;  // positions in X
  using Grains = Particles<MemorySpace, P>;
  typename Grains::PositionView x;
  typename Grains::RealView v, omega;
  typename Grains::SumView force, torque;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  double dt = 0;

  IntegratorViews(const Grains& p, double dt_)
      : x(p.x),
        v(p.v),
        omega(p.omega),
        force(p.force),
        torque(p.torque),
        radius(p.radius),
        mass(p.mass),
        frozen(p.frozen),
        dt(dt_) {}
};

// An integrator functor's base and its names (members of a dependent base must be named).
#define BAGNOLD_INTEGRATOR_VIEWS(MemorySpace, P)                                                                  \
  using Views = IntegratorViews<MemorySpace, P>;                                                                  \
  using typename Views::R, typename Views::X, typename Views::Grains;                                             \
  using Views::x, Views::v, Views::omega, Views::force, Views::torque, Views::radius, Views::mass, Views::frozen, \
      Views::dt

}  // namespace bagnold
