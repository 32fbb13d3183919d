// Contact history across neighbor rebuilds and periodic wraps (reference: exact carry-over of
// a known value, and the analytic opening rule).
//  - A gas of overlapping spheres translates as a whole (no relative motion) fast enough to
//    rebuild the list every few steps and wrap the box several times. Forces are negligible
//    (k_n = 1e-30) and mu is large, so each pair's u_t must come out as it went in (to rounding),
//    keyed by the pair's ids.
//  - A touching pair that separates has its u_t zeroed while its slot stays in the list.
#include <map>
#include <random>

#include "TestHarness.hpp"

namespace bagnold::test {

template <class T>
class History : public ::testing::Test {};
TYPED_TEST_SUITE(History, Backends, BackendName);

namespace {

using PairHistory = std::map<std::pair<GlobalId, GlobalId>, std::array<double, 3>>;

template <class ExecSpace>
PairHistory read_all(Simulation<ExecSpace>& sim) {
  const HostList<ExecSpace> h(sim);
  PairHistory out;
  for (int i = 0; i < h.n_owned; ++i)
    for (int k = h.offsets(i); k < h.offsets(i + 1); ++k) {
      const int j = h.partners(k);
      const double radsum = h.radius(i) + h.radius(j);
      if (h.distance2(i, j) < radsum * radsum)
        out[{h.gid(i), h.gid(j)}] = {h.shear(k, 0), h.shear(k, 1), h.shear(k, 2)};
    }
  return out;
}

// Give every pair overlapping by more than 1e-3 d a distinct u_t (|u_t| ~ 1e-3 d, so the Coulomb
// cap |F_t| <= mu |F_n| with mu = 100 never binds) in its tangent plane, opposite in the two rows.
template <class ExecSpace>
void seed_history(Simulation<ExecSpace>& sim) {
  HostList<ExecSpace> h(sim);
  for (int i = 0; i < h.n_owned; ++i)
    for (int k = h.offsets(i); k < h.offsets(i + 1); ++k) {
      const int j = h.partners(k);
      const GlobalId a = std::min(h.gid(i), h.gid(j)), b = std::max(h.gid(i), h.gid(j));
      const double sign = h.gid(i) == a ? 1.0 : -1.0;
      const double r = std::sqrt(h.distance2(i, j));
      if (r > 1.0 - 1e-3) continue;
      const double raw[3] = {1e-3 * a, 2e-3 * b, 1e-3 * (a + b)};
      double n[3], dot = 0;
      for (int d = 0; d < 3; ++d) n[d] = (h.x(i, d) - h.x(j, d)) / r, dot += raw[d] * n[d];
      for (int d = 0; d < 3; ++d) h.shear(k, d) = sign * 1e-3 * (raw[d] - dot * n[d]);
    }
  Kokkos::deep_copy(sim.state().list.shear, h.shear);
}

}  // namespace

TYPED_TEST(History, SurvivesRebuildsAndPeriodicWraps) {
  HostParticles p = empty_box(8.0, 7.0, 8.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GlobalId id = 1000;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 6; ++k)
        add_sphere(p, id += 3, {1.1 * i + 0.05 * u(rng), 1.1 * j + 0.05 * u(rng), 0.95 * k + 0.05 * u(rng) + 1},
                   {23.0, 17.0, 0.0});
  Scene scene = plain_scene(1e-30, 0.0, 100.0);
  scene.particles.max_initial_overlap = 0.2;  // overlaps are wanted: they make the contacts
  scene.run.dt = 1e-3;
  // LAMMPS's check: a rebuild every few steps (in the mean flow's frame a uniform motion is
  // rebuilt only when a grain has moved a ghost cut, kernels/SkinFrame.hpp)
  scene.run.skin_check = SkinCheck::Displacement;
  Simulation<TypeParam> sim(scene, p);
  seed_history(sim);
  const PairHistory before = read_all(sim);
  ASSERT_GT(before.size(), 200u);
  const int builds0 = sim.neighbor_builds();
  sim.run(2000);  // 46 d in x and 34 d in y: about 5 wraps each way
  const PairHistory after = read_all(sim);
  EXPECT_GT(sim.neighbor_builds() - builds0, 400);
  const HostParticles h = sim.to_host();
  EXPECT_GE(std::abs(h.image[0][0]), 5);
  EXPECT_GE(std::abs(h.image[0][1]), 4);
  ASSERT_EQ(after.size(), before.size());
  double worst = 0;
  int seeded = 0;
  for (const auto& [key, u0] : before) {
    const auto it = after.find(key);
    ASSERT_NE(it, after.end());
    const double size = std::sqrt(u0[0] * u0[0] + u0[1] * u0[1] + u0[2] * u0[2]);
    if (size == 0) continue;  // a barely touching pair left unseeded
    ++seeded;
    for (int d = 0; d < 3; ++d) worst = std::max(worst, std::abs(it->second[d] - u0[d]) / size);
  }
  // u_t is only re-projected on an unchanged tangent plane: equal to rounding
  EXPECT_LT(worst, 1e-10);
  EXPECT_GT(seeded, 200);
}

TYPED_TEST(History, ZeroedWhenTheContactOpens) {
  HostParticles p = empty_box(10.0, 10.0, 10.0);
  add_sphere(p, 1, {5.0, 5.0, 5.0}, {0.0, 0.0, 0.05});
  add_sphere(p, 2, {5.0, 5.999, 5.0}, {0.0, 0.2, -0.05});  // touching, separating along y
  Scene scene = plain_scene(2e5, 0.0, 10.0);
  Simulation<TypeParam> sim(scene, p);
  sim.run(2);
  EXPECT_GT(std::abs(contact_history(sim, 1, 2)[2]), 0.0) << "a touching pair accumulates shear";
  sim.run(200);  // now a few hundredths of d apart, within the skin: the slot remains, zeroed
  auto& s = sim.state();
  EXPECT_GT(s.list.n_slots, 0);
  const auto u = contact_history(sim, 1, 2);
  EXPECT_EQ(u[0], 0.0);
  EXPECT_EQ(u[1], 0.0);
  EXPECT_EQ(u[2], 0.0);
}

}  // namespace bagnold::test
