// No NaN propagates silently (reference: the contract in README.md): a state that stops being
// finite is reported by the next thermo evaluation, and a position that does by the next step
// (tests/test_hard_cases.cpp); the driver turns either into exit code 3.
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "scene/InitialState.hpp"
#include "engine/MemoryTracker.hpp"
#include "TestHarness.hpp"
#include "kernels/Diagnostics.hpp"
#include "kernels/VelocityVerlet.hpp"
#include "io/LammpsData.hpp"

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
  // a small skin, so that the steps cross several rebuilds in the mean flow's frame (about every
  // 25 steps; with the default skin the first comes after some 170: kernels/SkinFrame.hpp)
  scene.run.skin = 0.015;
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

// Large host Views are advised onto transparent huge pages before their first touch (reference:
// the kernel's own record of the advice, the "hg" flag of the mapping in /proc/self/smaps): the
// middle of a 16 MiB View carries the flag. Skipped where the kernel has no transparent huge pages.
TEST(Memory, LargeHostViewsAreAdvisedOntoHugePages) {
  if (!std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled")) GTEST_SKIP() << "no transparent huge pages";
  memory::start_tracking();
  // the VmFlags of the mapping that holds address a
  auto flags_at = [](const void* a) {
    const auto at = reinterpret_cast<std::uintptr_t>(a);
    std::ifstream smaps("/proc/self/smaps");
    std::string line;
    bool inside = false;
    while (std::getline(smaps, line)) {
      std::uintptr_t lo = 0, hi = 0;
      char dash = 0;
      std::istringstream range(line);
      if (range >> std::hex >> lo >> dash >> hi && dash == '-') inside = lo <= at && at < hi;
      if (inside && line.rfind("VmFlags:", 0) == 0) return line;
    }
    return std::string("(no mapping)");
  };
  Kokkos::View<double*, Kokkos::HostSpace> large("Test::large", std::size_t(2) << 20);  // 16 MiB
  const char* middle = reinterpret_cast<const char*>(large.data()) + (std::size_t(8) << 20);
  const std::string flags = flags_at(middle);
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;
  EXPECT_EQ(large(std::size_t(1) << 20), 0.0);  // (still a zeroed View)
}

// A step that leaves its closing half-kick to the next step's drift pass (Simulation::step's
// leave_kick, which `bagnold run` and Simulation::run use between outputs) gives the same bits
// as finished steps (reference: the unfused integrator, the same scene side by side): 150 steps
// of the LAMMPS benchmark, friction, rotation and neighbor rebuilds included. While a kick is
// left, the readers of velocities refuse to run.
TYPED_TEST(Numerics, LeftKicksGiveTheSameBitsAsFinishedSteps) {
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  // a small skin, so that the steps cross several rebuilds in the mean flow's frame (about every
  // 25 steps; with the default skin the first comes after some 170: kernels/SkinFrame.hpp)
  scene.run.skin = 0.015;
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

// The fused pass (both half-kicks and the drift; on host backends it runs on packs of grains)
// against the three per-grain passes it replaces, bit for bit, for every dimension, rotation and
// precision: random grains, a few frozen, a count that leaves packs a tail. Reference: the
// per-grain passes (VelocityVerlet's HalfKick and Drift operators), which finished steps use;
// and the skin check's maximum, in a mean flow's frame, against the one from the positions.
template <int Dim, bool Rotation, Precision P, class Space>
void expect_fused_pass_equals_three(const char* what) {
  using M = typename Space::memory_space;
  const int n = 1003;
  Particles<M, P> p;  // stored as the precision keeps them
  p.reserve(n);
  p.reserve_owned_only(n);  // (x_at_build)
  p.n_owned = n;
  std::mt19937_64 random(Dim * 10 + Rotation + 100 * static_cast<int>(P));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto h = [](auto view) { return Kokkos::create_mirror(Kokkos::HostSpace(), view); };  // (copies, never aliases)
  // (one declaration per stored type: in mixed, x is double and v float)
  auto x = h(p.x), b = h(p.x_at_build);
  auto v = h(p.v), w = h(p.omega);
  auto f = h(p.force), t = h(p.torque);
  auto radius = h(p.radius), mass = h(p.mass);
  auto frozen = h(p.frozen);
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) {
      x(i, d) = 20 * u(random), v(i, d) = u(random), w(i, d) = 3 * u(random);
      f(i, d) = 50 * u(random), t(i, d) = 5 * u(random);
      b(i, d) = x(i, d) + 1e-2 * u(random);
    }
    radius(i) = 0.5 + 0.1 * u(random);
    mass(i) = 0.52 + 0.2 * u(random);
    frozen(i) = i % 37 == 5;
  }
  // (one call per View: nvcc's front end rejects a braced list of pairs in a range-for)
  Kokkos::deep_copy(p.x, x);
  Kokkos::deep_copy(p.v, v);
  Kokkos::deep_copy(p.omega, w);
  Kokkos::deep_copy(p.force, f);
  Kokkos::deep_copy(p.torque, t);
  Kokkos::deep_copy(p.x_at_build, b);
  Kokkos::deep_copy(p.radius, radius);
  Kokkos::deep_copy(p.mass, mass);
  Kokkos::deep_copy(p.frozen, frozen);
  Particles<M, P> q = p;              // the same state in copies of every moving field
  const size_t rows = p.x.extent(0);  // (reserve's slack included)
  q.x = decltype(p.x)("x", rows), q.v = decltype(p.v)("v", rows), q.omega = decltype(p.omega)("omega", rows);
  Kokkos::deep_copy(q.x, p.x), Kokkos::deep_copy(q.v, p.v), Kokkos::deep_copy(q.omega, p.omega);

  const Space space;
  // the skin check in a mean flow's frame (kernels/SkinFrame.hpp): its shift since the build
  FlowShift shift;
  shift.base = {3e-3, Dim == 3 ? -2e-3 : 0.0, 1e-3};
  shift.per_z = {4e-4, Dim == 3 ? 1e-4 : 0.0, -2e-4};
  const VelocityVerlet<Dim, Rotation, M, P> three(p, 1e-3, 0.4, shift), fused(q, 1e-3, 0.4, shift);
  three.half_kick(space, n);
  three.half_kick(space, n);
  const double moved_three = three.drift(space, n);
  const double moved_fused = fused.kick_kick_drift(space, n);
  EXPECT_EQ(moved_three, moved_fused) << what << ": the largest displacement since the build";
  long differ = 0;
  auto xa = h(p.x), xb = h(q.x);
  auto va = h(p.v), wa = h(p.omega), vb = h(q.v), wb = h(q.omega);
  Kokkos::deep_copy(xa, p.x);
  Kokkos::deep_copy(va, p.v);
  Kokkos::deep_copy(wa, p.omega);
  Kokkos::deep_copy(xb, q.x);
  Kokkos::deep_copy(vb, q.v);
  Kokkos::deep_copy(wb, q.omega);
  // the maximum from the positions the drift left: the Gear path's reduction on the same backend,
  // and on a host backend (whose multiply-adds round as the kernels' do) grain by grain here
  EXPECT_EQ(moved_three, max_displacement_squared(space, p, shift))
      << what << ": the drift's maximum against the reduction's";
  if constexpr (host_backend<Space>) {
    double largest = 0;
    for (int i = 0; i < n; ++i) {
      if (frozen(i)) continue;
      const double dx = double(xa(i, 0)) - b(i, 0), dy = double(xa(i, 1)) - b(i, 1), dz = double(xa(i, 2)) - b(i, 2);
      const double r2 = squared_in_frame(dx, dy, dz, double(b(i, 2)), shift);
      largest = r2 > largest ? r2 : largest;
    }
    EXPECT_EQ(moved_three, largest) << what << ": the drift's maximum against the one from its positions";
  }
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) differ += (xa(i, d) != xb(i, d)) + (va(i, d) != vb(i, d)) + (wa(i, d) != wb(i, d));
  EXPECT_EQ(differ, 0) << what << ": components of x, v or w that differ in any bit";
  long moved = 0;
  // (x or v: in float a slow grain at x ~ 20 may move less than half an ulp of its position)
  for (int i = 0; i < n; ++i) moved += xb(i, 0) != x(i, 0) || vb(i, 0) != v(i, 0);
  EXPECT_EQ(moved, n - (n - 5 + 36) / 37) << what << ": every moving grain moves and no frozen one";
}

TYPED_TEST(Numerics, FusedKickKickDriftGivesTheBitsOfThreePasses) {
  expect_fused_pass_equals_three<3, true, Precision::Double, TypeParam>("3D, spins, double");
  expect_fused_pass_equals_three<3, false, Precision::Double, TypeParam>("3D, no spins, double");
  expect_fused_pass_equals_three<3, true, Precision::Mixed, TypeParam>("3D, spins, mixed");
  expect_fused_pass_equals_three<3, true, Precision::Float, TypeParam>("3D, spins, float");
  expect_fused_pass_equals_three<2, true, Precision::Double, TypeParam>("2D, spins, double");
  expect_fused_pass_equals_three<2, false, Precision::Float, TypeParam>("2D, no spins, float");
}

}  // namespace bagnold::test
