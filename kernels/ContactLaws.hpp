#pragma once
// Contact laws (Silbert et al. 2001, Eqs. 5-6): small device-callable structs holding the
// parameters and inline force functions. The generic contact loop (ContactForces.hpp) owns
// neighbor access, history and accumulation; a law only turns kinematics into forces.
#include "Vec3.hpp"

namespace bagnold {

struct SpringDashpotParameters {
  double kn = 0;       // normal stiffness
  double gamma_n = 0;  // normal damping rate
  double kt = 0;       // tangential stiffness
  double gamma_t = 0;  // tangential damping rate
  double mu = 0;       // friction coefficient
};

// Model L: f(delta/d) = 1.
struct LinearSpringDashpot {
  SpringDashpotParameters p;
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R scale(R /*overlap*/, R /*d_eff*/) const { return R(1); }
  // Normal force along n (positive pushes i away from j): f (k_n delta - gamma_n m_eff v_n),
  // in the arithmetic R of the run's precision.
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R normal(R f, R overlap, R vn, R meff) const {
    return f * (R(p.kn) * overlap - R(p.gamma_n) * meff * vn);
  }
};

// Model H: f(delta/d) = sqrt(delta/d), with d the harmonic mean of the two diameters
// (equal to d for a monodisperse pile, and the Hertz reduced radius 4 R_i R_j/(R_i+R_j) in general).
struct HertzSpringDashpot {
  SpringDashpotParameters p;
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R scale(R overlap, R d_eff) const { return square_root(overlap / d_eff); }
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R normal(R f, R overlap, R vn, R meff) const {
    return f * (R(p.kn) * overlap - R(p.gamma_n) * meff * vn);
  }
};

}  // namespace bagnold
