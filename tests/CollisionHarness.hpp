#pragma once
// Binary collisions in tests: src/engine/BinaryCollision.hpp, with the expectation that the pair touched.
#include "engine/BinaryCollision.hpp"
#include "TestHarness.hpp"

namespace bagnold::test {

constexpr double kMass = kUnitSphereMass;  // unit diameter, unit density

// The stated error of a Model L collision's restitution and contact time: the damping force
// jumps by gamma_n m_eff v when a contact starts and ends, somewhere inside a step, an O(dt)
// error of at most about gamma_n dt / 2, on top of velocity-Verlet's O(dt^2) phase error
// (pi / N)^2 / 24 for N steps per collision.
inline double verlet_bound(double gamma_n, double dt, double steps_per_collision) {
  return 0.5 * gamma_n * dt + 2 * std::pow(M_PI / steps_per_collision, 2) / 24;
}

template <class ExecSpace>
CollisionResult collide(const Scene& scene, double vn, double vt, bool frozen_partner, double x0 = 10.0,
                        double box_x = 40.0, double spin_z = 0.0, bool aimed = false) {
  const CollisionResult r = measure_collision<ExecSpace>(scene, vn, vt, frozen_partner, x0, box_x, spin_z, aimed);
  EXPECT_TRUE(r.touched) << "the pair did not touch and separate";
  return r;
}

}  // namespace bagnold::test
