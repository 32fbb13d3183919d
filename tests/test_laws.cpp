// Contact laws in isolation (reference: energy conservation of the elastic part, by finite
// differences). For a frictionless, undamped pair the normal force must be -dU/dr with
// U = k_n delta^2 / 2 (Model L) and U = (2/5) (k_n / sqrt(d_eff)) delta^(5/2) (Model H), for
// equal and unequal spheres; and the force must act along the line of centres, opposite on the two.
#include <gtest/gtest.h>

#include <cmath>

#include "../kernels/ContactForces.hpp"

namespace bagnold::test {

namespace {

using Frictionless = Effects<3, false, false, false, LeverArm::Radius, HistoryUpdate::Lammps, true>;

template <class Law>
Vec3 force_on_i(const Law& law, Vec3 del, double ri, double rj) {
  Vec3 u{0, 0, 0}, f{0, 0, 0}, t{0, 0, 0}, t_j{0, 0, 0};
  contact_force<Frictionless>(law, del, norm2(del), ri, rj, 4.0 * ri * rj / (ri + rj), Vec3{0, 0, 0}, Vec3{0, 0, 0}, Vec3{0, 0, 0}, 1.0, 1e-4,
                              true, u, f, t, t_j);
  return f;
}

double energy(bool hertz, double kn, double delta, double d_eff) {
  return hertz ? 0.4 * kn / std::sqrt(d_eff) * std::pow(delta, 2.5) : 0.5 * kn * delta * delta;
}

template <class Law>
void check_law(bool hertz) {
  const double kn = 2e5;
  const Law law{SpringDashpotParameters{kn, 0.0, 0.0, 0.0, 0.0}};
  for (const auto& [ri, rj] : {std::pair{0.5, 0.5}, std::pair{0.5, 1.0}, std::pair{0.3, 0.8}}) {
    const double d_eff = 4 * ri * rj / (ri + rj);
    for (double delta : {1e-4, 1e-3, 1e-2}) {
      const double r = ri + rj - delta;
      const Vec3 dir{0.6, -0.48, 0.64};  // unit vector
      const Vec3 f = force_on_i(law, r * dir, ri, rj);
      const double h = 1e-3 * delta;
      const double dU_dr = (energy(hertz, kn, delta - h, d_eff) - energy(hertz, kn, delta + h, d_eff)) / (2 * h);
      EXPECT_NEAR(dot(f, dir), -dU_dr, 1e-6 * std::abs(dU_dr)) << "R=" << ri << "," << rj << " delta=" << delta;
      EXPECT_NEAR(norm2(f - dot(f, dir) * dir), 0.0, 1e-20 * norm2(f)) << "force off the line of centres";
      const Vec3 g = force_on_i(law, -r * dir, rj, ri);
      EXPECT_NEAR(norm2(f + g), 0.0, 1e-24 * norm2(f)) << "Newton's third law";
    }
  }
}

}  // namespace

TEST(ContactLaws, ModelLIsMinusGradientOfHarmonicEnergy) { check_law<LinearSpringDashpot>(false); }
TEST(ContactLaws, ModelHIsMinusGradientOfHertzEnergy) { check_law<HertzSpringDashpot>(true); }

}  // namespace bagnold::test
