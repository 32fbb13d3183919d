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
  KOKKOS_INLINE_FUNCTION double scale(double /*overlap*/, double /*d_eff*/) const { return 1.0; }
  // Normal force along n (positive pushes i away from j): f (k_n delta - gamma_n m_eff v_n).
  KOKKOS_INLINE_FUNCTION double normal(double f, double overlap, double vn, double meff) const {
    return f * (p.kn * overlap - p.gamma_n * meff * vn);
  }
};

// Model H: f(delta/d) = sqrt(delta/d), with d the harmonic mean of the two diameters
// (equal to d for a monodisperse pile, and the Hertz reduced radius 4 R_i R_j/(R_i+R_j) in general).
struct HertzSpringDashpot {
  SpringDashpotParameters p;
  KOKKOS_INLINE_FUNCTION double scale(double overlap, double d_eff) const { return square_root(overlap / d_eff); }
  KOKKOS_INLINE_FUNCTION double normal(double f, double overlap, double vn, double meff) const {
    return f * (p.kn * overlap - p.gamma_n * meff * vn);
  }
};

}  // namespace bagnold
