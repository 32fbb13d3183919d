#pragma once
// Binary collisions in tests: src/BinaryCollision.hpp, with the expectation that the pair touched.
#include "BinaryCollision.hpp"
#include "TestHarness.hpp"

namespace bagnold::test {

template <class ExecSpace>
CollisionResult collide(const Scene& scene, double vn, double vt, bool frozen_partner, double x0 = 10.0, double box_x = 40.0,
                        double spin_z = 0.0, bool aimed = false) {
  const CollisionResult r = measure_collision<ExecSpace>(scene, vn, vt, frozen_partner, x0, box_x, spin_z, aimed);
  EXPECT_TRUE(r.touched) << "the pair did not touch and separate";
  return r;
}

}  // namespace bagnold::test
