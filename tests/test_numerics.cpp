// No NaN propagates silently (reference: the contract in README.md): a state that stops being
// finite is reported by the next thermo evaluation, and a position that does by the next step
// (tests/test_hard_cases.cpp); the driver turns either into exit code 3.
#include <limits>

#include "TestHarness.hpp"

namespace bagnold::test {

template <class T>
class Numerics : public ::testing::Test {};
TYPED_TEST_SUITE(Numerics, Backends, BackendName);

TYPED_TEST(Numerics, NonFiniteStateIsReported) {
  HostParticles p = empty_box(10.0, 10.0, 10.0);
  add_sphere(p, 1, {2.0, 5.0, 5.0}, {1.0, 0.0, 0.0});
  add_sphere(p, 2, {3.0005, 5.0, 5.0});
  Scene scene = plain_scene(2e5, 50.0, 0.5);
  Simulation<TypeParam> sim(scene, p);
  sim.run(3);
  EXPECT_NO_THROW(sim.thermo());
  auto f = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.force);
  f(1, 0) = std::numeric_limits<double>::quiet_NaN();
  Kokkos::deep_copy(sim.state().particles.force, f);
  EXPECT_THROW(sim.thermo(), NumericalError);  // a force, before any position is touched
  EXPECT_THROW(sim.run(3), NumericalError);    // the half-kick and drift carry it into a position
}

}  // namespace bagnold::test
