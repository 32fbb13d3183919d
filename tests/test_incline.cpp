// A sphere on a rough incline made of frozen spheres (square lattice of spacing s, same
// diameter d). Derivation (statics, reference: analytic): resting in a hollow the sphere touches
// four base spheres; its centre is h = sqrt(d^2 - s^2/2) above their plane. Tilted by theta about
// y, it can only leave by pivoting over the two downhill spheres, whose contact line lies s/2
// downhill of the centre; it stays put while the weight passes uphill of that line:
//     tan(theta) < (s/2) / h.
// Contacts are frictional and stuck below the threshold (tangential forces hold no matter how
// the weight splits), so the criterion holds with or without friction. Above it the sphere
// leaves the hollow and runs down the incline. Rolling vs sliding: on a nearly flat bed
// (small s) the classic rolling-without-slip condition tan(theta) < (7/2) mu applies, so the
// contact-point slip v_x - R w_y stays small with mu = 0.5 and grows with mu = 0.05.
#include "TestHarness.hpp"

namespace bagnold::test {

template <class T>
class Incline : public ::testing::Test {};
TYPED_TEST_SUITE(Incline, Backends, BackendName);

namespace {

constexpr int kBase = 12;  // base spheres per side

template <class ExecSpace>
HostParticles run_on_incline(double spacing, double theta, double mu, double time, bool lift = false) {
  const double L = kBase * spacing;
  HostParticles p = empty_box(L, L, 20);
  GlobalId id = 10;
  for (int i = 0; i < kBase; ++i)
    for (int j = 0; j < kBase; ++j)
      add_sphere(p, id++, {(i + 0.5) * spacing, (j + 0.5) * spacing, 0.5}, {0, 0, 0}, 1.0, 2);
  const double h = std::sqrt(1.0 - 0.5 * spacing * spacing);
  // in the hollow at the middle of the bed, a hair above contact
  add_sphere(p, 1, {0.5 * L, 0.5 * L, 0.5 + h + (lift ? 0.05 : 1e-4)});
  Scene scene = plain_scene(2e5, 50.0, mu);
  scene.particles.frozen_types = {2};
  scene.gravity = 1.0;
  scene.theta_degrees = theta;
  Simulation<ExecSpace> sim(scene, p);
  sim.run(static_cast<long>(time / scene.run.dt));
  return sim.to_host();
}

const std::array<double, 3>* moving(const HostParticles& h, size_t* index = nullptr) {
  for (size_t i = 0; i < h.size(); ++i)
    if (h.gid[i] == 1) {
      if (index) *index = i;
      return &h.x[i];
    }
  return nullptr;
}

}  // namespace

TYPED_TEST(Incline, StaysInHollowBelowTheGeometricAngleAndLeavesAbove) {
  const double s = 0.8;
  const double h = std::sqrt(1.0 - 0.5 * s * s);
  const double theta_c = std::atan(0.5 * s / h) * 180.0 / M_PI;  // 27.4 degrees for s = 0.8
  for (double mu : {0.0, 0.5}) {
    const HostParticles below = run_on_incline<TypeParam>(s, theta_c - 4.0, mu, 4.0);
    size_t i = 0;
    const auto& xb = *moving(below, &i);
    const double L = kBase * s;
    // image-unwrapped x displacement from the start
    const double dx_below = xb[0] + below.image[i][0] * L - 0.5 * L;
    EXPECT_LT(std::abs(dx_below), 0.02) << "mu=" << mu << ": should stay in its hollow at " << theta_c - 4.0 << " deg";
    const HostParticles above = run_on_incline<TypeParam>(s, theta_c + 4.0, mu, 4.0);
    const auto& xa = *moving(above, &i);
    const double dx_above = xa[0] + above.image[i][0] * L - 0.5 * L;
    // no equilibrium above theta_c: the sphere tips over the downhill pair, which is s/2 away
    EXPECT_GT(dx_above, 0.5 * s) << "mu=" << mu << ": should leave its hollow at " << theta_c + 4.0 << " deg";
  }
}

TYPED_TEST(Incline, RollsWhenFrictionSufficesAndSlidesOtherwise) {
  const double s = 0.3, theta = 20.0;  // tan 20 = 0.36; geometric trap at 8.7 degrees
  for (double mu : {0.5, 0.05}) {
    const HostParticles h = run_on_incline<TypeParam>(s, theta, mu, 2.0, true);
    size_t i = 0;
    moving(h, &i);
    const double vx = h.v[i][0], wy = h.omega[i][1];
    ASSERT_GT(vx, 0.3) << "the sphere should be moving downhill";
    const double slip = (vx - 0.5 * wy) / vx;  // contact-point velocity over centre velocity
    if (mu == 0.5)
      EXPECT_LT(std::abs(slip), 0.1) << "tan(theta) < 3.5 mu: rolls without slipping";
    else
      EXPECT_GT(slip, 0.3) << "tan(theta) > 3.5 mu: slides";
  }
}

}  // namespace bagnold::test
