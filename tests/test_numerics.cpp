// No NaN propagates silently (reference: the contract in README.md): a state that stops being
// finite is reported by the next thermo evaluation, and a position that does by the next step
// (tests/test_hard_cases.cpp); the driver turns either into exit code 3.
#include <limits>

#include "InitialState.hpp"
#include "MemoryTracker.hpp"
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

// Data stays on the device (reference: the contract in ARCHITECTURE.md, "Memory"): 200 steps of
// the LAMMPS benchmark, neighbor rebuilds and re-sorts included, make no deep copy between host
// and device memory. On a device backend a deliberate copy in a step is counted, so the counter
// is live; on a host backend every View is host memory and no copy can cross.
TYPED_TEST(Numerics, StepsCopyNothingBetweenHostAndDevice) {
  memory::start_tracking();
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  Simulation<TypeParam> sim(scene, read_lammps_data(scene.particles.lammps_data));
  const auto before = memory::step_copies();
  memory::begin_step();
  for (int k = 0; k < 200; ++k) sim.step(nullptr);
  memory::end_step();
  EXPECT_GT(sim.neighbor_builds(), 3) << "the steps must cross rebuilds";
  EXPECT_EQ(memory::step_copies(), before);
  using memory_space = typename TypeParam::memory_space;
  if constexpr (!Kokkos::SpaceAccessibility<Kokkos::HostSpace, memory_space>::accessible) {
    memory::begin_step();
    auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.gid);
    memory::end_step();
    EXPECT_EQ(memory::step_copies(), before + 1);
    EXPECT_EQ(gid.extent(0), sim.state().particles.gid.extent(0));
  }
}

// A step that leaves its closing half-kick to the next step's drift pass (Simulation::step's
// leave_kick, which `bagnold run` and Simulation::run use between outputs) gives the same bits
// as finished steps (reference: the unfused integrator, the same scene side by side): 150 steps
// of the LAMMPS benchmark, friction, rotation and neighbor rebuilds included. While a kick is
// left, the readers of velocities refuse to run.
TYPED_TEST(Numerics, LeftKicksGiveTheSameBitsAsFinishedSteps) {
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  Simulation<TypeParam> finished(scene, initial);
  Simulation<TypeParam> left(scene, initial);
  for (int k = 0; k < 150; ++k) finished.step(nullptr);
  for (int k = 0; k < 150; ++k) left.step(nullptr, /*leave_kick=*/true);
  EXPECT_GT(left.neighbor_builds(), 2) << "the steps must cross rebuilds";
  EXPECT_THROW(left.thermo(), std::logic_error);
  EXPECT_THROW(left.to_host(), std::logic_error);
  left.finish_kick();
  const HostParticles a = finished.to_host(), b = left.to_host();
  ASSERT_EQ(a.size(), b.size());
  long differ = 0;
  for (size_t i = 0; i < a.size(); ++i)
    differ += a.gid[i] != b.gid[i] || a.x[i] != b.x[i] || a.v[i] != b.v[i] || a.omega[i] != b.omega[i];
  EXPECT_EQ(differ, 0) << "grains whose position, velocity or spin differ in any bit";
  EXPECT_EQ(finished.thermo().ke_rot, left.thermo().ke_rot);
}

}  // namespace bagnold::test
