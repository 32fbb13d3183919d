// Neighbor list against a brute-force N^2 search with minimum-image distances (reference:
// brute force), including pairs across the periodic faces, frozen-frozen exclusion, rows sorted
// by global id, regrowth of the slot storage, and the 2D instantiation of the same kernels; the
// half list holds each pair of owned moving grains once and gives the full list's forces; ghosts
// are their owners' periodic images.
#include <iostream>
#include <map>
#include <random>
#include <set>

#include "kernels/NeighborBuild.hpp"
#include "TestHarness.hpp"
#include "io/LammpsData.hpp"

namespace bagnold::test {

template <class T>
class Neighbors : public ::testing::Test {};
TYPED_TEST_SUITE(Neighbors, Backends, BackendName);

namespace {

HostParticles random_gas(int n, double lx, double ly, double lz, unsigned seed, bool polydisperse) {
  HostParticles p = empty_box(lx, ly, lz);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    const double d = polydisperse ? 0.6 + 0.8 * u(rng) : 1.0;
    add_sphere(p, 100 + 7 * i, {lx * u(rng), ly * u(rng), lz * u(rng)}, {0, 0, 0}, d, u(rng) < 0.3 ? 2 : 1);
  }
  return p;
}

// gid pairs (i, j) within R_i + R_j + skin under minimum image, i not frozen, not both frozen.
std::set<std::pair<GlobalId, GlobalId>> brute_force_pairs(const HostParticles& p, double skin) {
  std::set<std::pair<GlobalId, GlobalId>> pairs;
  for (size_t i = 0; i < p.size(); ++i) {
    if (p.type[i] == 2) continue;
    for (size_t j = 0; j < p.size(); ++j) {
      if (i == j) continue;
      const double r2 = minimum_image_distance2(p.box, p.x[i], p.x[j]);
      const double cut = p.radius[i] + p.radius[j] + skin;
      if (r2 < cut * cut) pairs.insert({p.gid[i], p.gid[j]});
    }
  }
  return pairs;
}

template <class ExecSpace>
std::set<std::pair<GlobalId, GlobalId>> list_pairs(Simulation<ExecSpace>& sim, bool* sorted) {
  const HostList<ExecSpace> h(sim);
  std::set<std::pair<GlobalId, GlobalId>> pairs;
  *sorted = true;
  for (int i = 0; i < h.n_owned; ++i)
    for (int k = h.offsets(i); k < h.offsets(i + 1); ++k) {
      const bool inserted = pairs.insert({h.gid(i), h.gid(h.partners(k))}).second;
      EXPECT_TRUE(inserted) << "pair listed twice in one row";
      if (k > h.offsets(i) && h.gid(h.partners(k - 1)) >= h.gid(h.partners(k))) *sorted = false;
    }
  return pairs;
}

}  // namespace

// The pairs a half list holds (kernels/NeighborList.hpp): a pair of owned moving grains once, in
// the smaller gid's row; a pair with a frozen grain, or one that meets only across a periodic face
// (through a ghost image, on one rank), as in the full list.
std::set<std::pair<GlobalId, GlobalId>> half_of(const std::set<std::pair<GlobalId, GlobalId>>& full,
                                                const HostParticles& p) {
  std::map<GlobalId, size_t> at;
  for (size_t i = 0; i < p.size(); ++i) at[p.gid[i]] = i;
  std::set<std::pair<GlobalId, GlobalId>> half;
  for (const auto& [a, b] : full) {
    const size_t i = at.at(a), j = at.at(b);
    bool across = false;
    for (int d = 0; d < 3; ++d)
      across = across || (p.box.periodic[d] && std::abs(p.x[i][d] - p.x[j][d]) > 0.5 * p.box.length(d));
    if (a < b || across || p.type[j] == 2) half.insert({a, b});
  }
  return half;
}

TYPED_TEST(Neighbors, MatchesBruteForceAcrossPeriodicFaces) {
  for (bool poly : {false, true}) {
    for (NeighborListKind kind : {NeighborListKind::Full, NeighborListKind::Half}) {
      const bool half = kind == NeighborListKind::Half;
      HostParticles p = random_gas(600, 9.0, 7.0, 6.0, 42 + poly, poly);
      Scene scene = plain_scene();
      scene.particles.frozen_types = {2};
      scene.particles.max_initial_overlap = 10.0;  // a random gas overlaps; only the list is tested
      scene.run.skin = 0.3;
      scene.run.neighbor_list = kind;
      if (half && !host_backend<TypeParam>) {  // a half list needs a host backend, and says so
        EXPECT_THROW((Simulation<TypeParam>(scene, p)), SceneError);
        continue;
      }
      Simulation<TypeParam> sim(scene, p);
      EXPECT_EQ(sim.state().list.half, half);
      bool sorted = false;
      const auto got = list_pairs(sim, &sorted);
      const auto full = brute_force_pairs(p, scene.run.skin);
      const auto want = half ? half_of(full, p) : full;
      EXPECT_TRUE(sorted) << "rows must be sorted by partner gid";
      EXPECT_EQ(got.size(), want.size());
      EXPECT_TRUE(got == want) << "neighbor pairs differ from the brute-force search (polydisperse=" << poly
                               << ", half=" << half << ")";
      if (half) EXPECT_LT(got.size() + 1000, full.size()) << "a half list holds a pair of moving grains once";
      int across = 0;
      for (const auto& [a, b] : want) {
        const size_t i = (a - 100) / 7, j = (b - 100) / 7;
        if (std::abs(p.x[i][0] - p.x[j][0]) > 4.5 || std::abs(p.x[i][1] - p.x[j][1]) > 3.5) ++across;
      }
      EXPECT_GT(across, 20) << "the test must include pairs across the periodic faces";
      // the thermo contact count: touching pairs, each once (brute force again)
      long touching = 0;
      for (size_t i = 0; i < p.size(); ++i)
        for (size_t j = i + 1; j < p.size(); ++j) {
          if (p.type[i] == 2 && p.type[j] == 2) continue;
          const double r2 = minimum_image_distance2(p.box, p.x[i], p.x[j]);
          if (r2 < (p.radius[i] + p.radius[j]) * (p.radius[i] + p.radius[j])) ++touching;
        }
      EXPECT_GT(touching, 50);
      EXPECT_EQ(sim.thermo().contacts, touching);
    }
  }
}

// The skin check in the frame of the mean flow (kernels/SkinFrame.hpp) lets grains move far
// further than half the skin between builds; the list must still hold every pair that touches.
// Reference: brute force over all pairs (minimum image) at every step, against the list in use
// then: (a) a sheared flow down a frozen base, where the same flow without rebuilds misses
// contacts (so the check can fail) and LAMMPS's check rebuilds more often; (b) a shear flow in a
// box periodic in z, where grains facing each other across the z face slide past each other at
// the full velocity jump, which a sheared frame would not see (the frame gets no shear there).
template <class Space>
struct SkinCheckTally {
  long missed = 0, formed = 0;
  int in_frame = 0, builds = 0;
  int first_rebuild = 0;  // the step (counted from 1) of the first build after the initial one; 0: none
};

template <class Space>
SkinCheckTally<Space> tally_skin_check(const Scene& scene, const HostParticles& p, int steps) {
  Simulation<Space> sim(scene, p);
  std::set<std::pair<GlobalId, GlobalId>> seen;                            // every pair that touched at some step
  const auto at_start = brute_force_pairs(sim.to_host(), scene.run.skin);  // the first list's pairs
  SkinCheckTally<Space> t;
  for (int n = 0; n < steps; ++n) {
    sim.step();
    if (t.first_rebuild == 0 && sim.neighbor_builds() > 1) t.first_rebuild = n + 1;
    t.in_frame += sim.skin_frame().in_use;
    bool sorted = false;
    const auto listed = list_pairs(sim, &sorted);
    for (const auto& pair : brute_force_pairs(sim.to_host(), 0.0)) {
      seen.insert(pair);
      t.missed += listed.count(pair) == 0;
    }
  }
  for (const auto& pair : seen) t.formed += at_start.count(pair) == 0;
  t.builds = sim.neighbor_builds();
  return t;
}

// 8 x 6 columns of 8 grains on a jittered lattice, spacing 1.1 d, in the shear flow v_x = 4 (z - z0)
// with a spread of 2 d per time unit in every component
HostParticles jittered_shear_flow(bool periodic_z, double z_first, double z0) {
  HostParticles p = empty_box(8.8, 6.6, periodic_z ? 8.8 : 20.0, periodic_z);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  GlobalId id = 1;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 6; ++j) {
      if (!periodic_z) add_sphere(p, id++, {1.1 * i + 0.55, 1.1 * j + 0.55, 0.5}, {0, 0, 0}, 1.0, 2);  // a frozen base
      for (int k = 0; k < 8; ++k) {
        const double z = z_first + 1.1 * k + 0.15 * u(rng);
        add_sphere(p, id++, {1.1 * i + 0.55 + 0.15 * u(rng), 1.1 * j + 0.55 + 0.15 * u(rng), z},
                   {4.0 * (z - z0) + 2.0 * u(rng), 2.0 * u(rng), 2.0 * u(rng)});
      }
    }
  return p;
}

TYPED_TEST(Neighbors, MeanFlowSkinCheckMissesNoContact) {
  const HostParticles p = jittered_shear_flow(false, 1.6, 0.0);
  Scene scene = plain_scene(2e5, 50.0, 0.5);
  scene.gravity = 1.0;
  scene.theta_degrees = 26.0;
  scene.particles.frozen_types = {2};
  scene.particles.max_initial_overlap = 0.2;
  scene.run.neighbor_list = NeighborListKind::Full;  // (every backend; a row holds all its pairs)
  const int steps = 1500;  // adjacent layers slide 0.7 d past each other, grains 0.4 d apart: many skins
  const auto flow = tally_skin_check<TypeParam>(scene, p, steps);
  EXPECT_EQ(flow.missed, 0) << "touching pairs the list did not hold";
  EXPECT_GT(flow.formed, 300) << "the flow must bring pairs into contact from beyond the first list's reach";
  EXPECT_GT(flow.in_frame, steps / 2) << "the mean flow's frame must be in use";
  EXPECT_GE(flow.builds, 3);
  Scene never = scene;
  never.run.rebuild_every = 100000;
  EXPECT_GT(tally_skin_check<TypeParam>(never, p, steps).missed, 100)
      << "without rebuilds the list must miss contacts, or this test tests nothing";
  scene.run.skin_check = SkinCheck::Displacement;
  Simulation<TypeParam> lammps_check(scene, p);
  lammps_check.run(steps);
  EXPECT_LT(flow.builds, lammps_check.neighbor_builds()) << "the frame must save rebuilds in a shear flow";

  // (b) periodic in z, no base, no gravity: v_x jumps by 4 x 8.8 d per time unit across the z face
  Scene periodic = plain_scene(2e5, 50.0, 0.5);
  periodic.particles.max_initial_overlap = 0.2;
  periodic.run.neighbor_list = NeighborListKind::Full;
  const auto across = tally_skin_check<TypeParam>(periodic, jittered_shear_flow(true, 0.55, 4.4), 600);
  EXPECT_EQ(across.missed, 0) << "touching pairs the list did not hold, periodic in z";
  EXPECT_GT(across.formed, 100) << "the flow must bring pairs into contact from beyond the first list's reach";
}

// Four layers of a square lattice (spacing 1.1 d, every other layer shifted by half a spacing
// in x, 0.98 d apart in z, slightly jittered: nothing touches at the start) in a plain shear
// v_x = 4 (z - z_mid) with a spread of only 0.05 d per time unit, no base and no gravity. Grains
// of adjacent layers slide past each other at 3.9 d per time unit, so a pair that the list left
// out at a build (farther than 1.1 d apart: |dx| > 0.5 d) touches after a slide of 0.3 d or so
// (|dx| < 0.2 d), while each grain's own displacement in the frame stays far below half the
// skin. So it is the shear's part of the skin check, L t (2 R_max + skin), that must call the
// rebuilds here, about every 0.02 time units.
HostParticles sliding_layers() {
  HostParticles p = empty_box(8.8, 6.6, 20.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double z_mid = 1.6 + 1.5 * 0.98;
  GlobalId id = 1;
  for (int k = 0; k < 4; ++k)
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 6; ++j) {
        const double z = 1.6 + 0.98 * k + 0.005 * u(rng);
        add_sphere(p, id++, {1.1 * i + 0.55 * (k % 2) + 0.04 * u(rng), 1.1 * j + 0.55 + 0.02 * u(rng), z},
                   {4.0 * (z - z_mid) + 0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng)});
      }
  return p;
}

// (c) The check must count the shear. Reference: brute force, as above, and the analytic time
// at which the shear uses up the skin. Checked against Simulation::needs_rebuild without its
// term L t (2 R_max + skin), built outside the tree (Serial): there no rebuild came in the first
// 400 steps (it would fail the window below) and the list missed 75 030 pair-steps of contact
// here, while (a) and (b) still passed.
TYPED_TEST(Neighbors, MeanFlowSkinCheckCountsTheShear) {
  Scene scene = plain_scene(2e5, 50.0, 0.5);
  scene.run.neighbor_list = NeighborListKind::Full;
  const int steps =
      1500;  // adjacent layers slide 0.59 d past each other; the first contacts form after about 700 steps
  const auto sheared = tally_skin_check<TypeParam>(scene, sliding_layers(), steps);
  EXPECT_EQ(sheared.missed, 0) << "touching pairs the list did not hold";
  EXPECT_GT(sheared.formed, 100) << "the shear must bring pairs into contact from beyond the first list's reach";
  EXPECT_EQ(sheared.in_frame, steps) << "the mean flow's frame must be in use";

  // before any contact: 2 p + L t (2 R_max + skin) reaches the skin at
  // t = 0.1 / (2 x 0.087 + 4 x 1.1) = 0.0219, step 219 (p grows at most at the spread, 0.05 sqrt 3)
  EXPECT_GE(sheared.first_rebuild, 215) << "rebuilt before the skin was used up";
  EXPECT_LE(sheared.first_rebuild, 228)
      << "the shear's part of the skin (0.0227 time units on its own) was not counted";
}

TYPED_TEST(Neighbors, SlotStorageGrowsInsteadOfTruncating) {
  HostParticles p = random_gas(400, 8.0, 8.0, 4.0, 7, false);
  Scene scene = plain_scene();
  scene.particles.frozen_types = {2};
  scene.particles.max_initial_overlap = 10.0;
  scene.run.skin = 0.1;
  scene.run.neighbor_list = NeighborListKind::Full;  // compared with the brute-force pairs as they are
  Simulation<TypeParam> sim(scene, p);
  auto& s = sim.state();
  // A much larger skin needs several times the slots the first build allocated.
  const int slots_before = s.list.n_slots;
  s.skin = 1.0;
  s.ghost_cut = 1.0 + s.skin;
  s.halo.build(s.space, s.particles, s.ghost_cut);
  bin_particles<3>(s.space, s.particles, s.ghost_cut, s.bins);
  build_neighbor_list<3>(s.space, s.particles, s.bins, s.skin, s.list);
  EXPECT_GT(s.list.n_slots, 2 * slots_before);
  EXPECT_GE(s.list.regrowths, 1);
  bool sorted = false;
  EXPECT_TRUE(list_pairs(sim, &sorted) == brute_force_pairs(p, 1.0));
}

// Every ghost is a periodic image of its owner (found by gid): the same velocity and spin to the
// bit, and each coordinate the owner's, or the owner's plus or minus the box length as one
// addition rounds it (reference: the definition of an image, grain by grain). The steps move the
// owners without a rebuild, so the per-step update is what is checked, and the corners' images,
// two shifts each, check the chain of swaps they came through (src/engine/HaloExchange.hpp).
TYPED_TEST(Neighbors, GhostsAreImagesOfTheirOwners) {
  HostParticles p = empty_box(8.4, 6.0, 6.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  GlobalId id = 5;
  for (int i = 0; i < 7; ++i)
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 4; ++k)  // 1.2 d apart, jittered 0.05 d: nobody touches
        add_sphere(p, id += 3, {1.2 * i + 0.6 + 0.05 * u(rng), 1.2 * j + 0.6 + 0.05 * u(rng), 1.2 * k + 0.8},
                   {u(rng), u(rng), u(rng)});
  for (auto& w : p.omega) w = {u(rng), u(rng), u(rng)};
  Scene scene = plain_scene();
  scene.run.skin = 0.3;
  Simulation<TypeParam> sim(scene, p);
  long corners = 0, shifted = 0;
  for (int step = 0; step < 30; ++step) {
    sim.step();
    const auto& q = sim.state().particles;
    const auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), q.x);
    const auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), q.v);
    const auto omega = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), q.omega);
    const auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), q.gid);
    std::map<GlobalId, int> owner;
    for (int i = 0; i < q.n_owned; ++i) owner[gid(i)] = i;
    ASSERT_GT(q.n_ghost, 50);
    for (int g = q.n_owned; g < q.n_local(); ++g) {
      ASSERT_EQ(owner.count(gid(g)), 1u) << "ghost " << g << " has no owner";
      const int i = owner[gid(g)];
      int crossed = 0;
      for (int d = 0; d < 3; ++d) {
        EXPECT_EQ(v(g, d), v(i, d)) << "ghost of gid " << gid(g) << ", step " << step;
        EXPECT_EQ(omega(g, d), omega(i, d)) << "ghost of gid " << gid(g) << ", step " << step;
        const double length = p.box.length(d);
        const bool image = x(g, d) == x(i, d) + 0.0 || x(g, d) == x(i, d) + length || x(g, d) == x(i, d) + -length;
        EXPECT_TRUE(image) << "ghost of gid " << gid(g) << ", axis " << d << ": " << x(g, d) << " against " << x(i, d);
        crossed += x(g, d) != x(i, d) + 0.0;
      }
      EXPECT_GE(crossed, 1) << "a ghost on one rank is a shifted copy";
      corners += crossed == 2;
      shifted += crossed >= 1;
    }
  }
  EXPECT_EQ(sim.neighbor_builds(), 1) << "the steps must use the per-step update, not a rebuild";
  EXPECT_GT(corners, 30 * 10) << "corner images (x and y shifts) must be in the test";
  EXPECT_GT(shifted, corners);
}

TYPED_TEST(Neighbors, TwoDimensionalBinningMatchesBruteForce) {
  using M = typename TypeParam::memory_space;
  const int n = 300;
  Particles<M> p;
  p.reserve(n);
  p.n_owned = n;
  auto x = Kokkos::create_mirror_view(p.x);
  auto radius = Kokkos::create_mirror_view(p.radius);
  auto gid = Kokkos::create_mirror_view(p.gid);
  auto frozen = Kokkos::create_mirror_view(p.frozen);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = 20 * u(rng);
    x(i, 1) = 0.0;
    x(i, 2) = 10 * u(rng);
    radius(i) = 0.5;
    gid(i) = n - i;  // reversed ids: sorting is exercised
    frozen(i) = 0;
  }
  Kokkos::deep_copy(p.x, x);
  Kokkos::deep_copy(p.radius, radius);
  Kokkos::deep_copy(p.gid, gid);
  Kokkos::deep_copy(p.frozen, frozen);
  CellBins<M> bins;
  NeighborList<M> list;
  const double skin = 0.2;
  bin_particles<2>(TypeParam(), p, 1.0 + skin, bins);
  EXPECT_EQ(bins.n[1], 1);
  build_neighbor_list<2>(TypeParam(), p, bins, skin, list);
  auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.offsets);
  auto partners = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.partners);
  long brute = 0;
  for (int i = 0; i < n; ++i) {
    std::set<int> want, got;
    for (int j = 0; j < n; ++j) {
      const double dx = x(i, 0) - x(j, 0), dz = x(i, 2) - x(j, 2);
      if (j != i && dx * dx + dz * dz < (1.0 + skin) * (1.0 + skin)) want.insert(j);
    }
    for (int k = offsets(i); k < offsets(i + 1); ++k) got.insert(partners(k));
    EXPECT_EQ(got, want) << "row " << i;
    brute += static_cast<long>(want.size());
  }
  EXPECT_GT(brute, 100);
}

// The half list's force loop against the full list's (reference: the full list, whose rows are
// checked against brute force above), on the LAMMPS benchmark after 100 steps, so that contacts
// carry history across rebuilds and stick: every grain's force, torque and position. The two
// orders of summation differ in rounding only, amplified by 100 steps of chaotic dynamics (the
// measured difference is about 1e-11 of the largest force); a missing reaction, a wrong torque
// arm or lost history would be a difference of order one.
TYPED_TEST(Neighbors, HalfAndFullListsGiveTheSameForces) {
  if constexpr (!host_backend<TypeParam>)
    GTEST_SKIP() << "a half list needs a host backend (refused: MatchesBruteForceAcrossPeriodicFaces)";
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  // a small skin, so that the steps cross several rebuilds in the mean flow's frame (about every
  // 25 steps; with the default skin the first comes after some 170: kernels/SkinFrame.hpp)
  scene.run.skin = 0.015;
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  struct Grain {
    std::array<double, 3> x, f, t;
  };
  auto run = [&](NeighborListKind kind, ThermoRow& row) {
    scene.run.neighbor_list = kind;
    Simulation<TypeParam> sim(scene, initial);
    sim.run(100);
    row = sim.thermo();
    auto& p = sim.state().particles;
    auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
    auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.x);
    auto f = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.force);
    auto t = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.torque);
    std::map<GlobalId, Grain> grains;
    for (int i = 0; i < p.n_owned; ++i)
      grains[gid(i)] = {{x(i, 0), x(i, 1), x(i, 2)}, {f(i, 0), f(i, 1), f(i, 2)}, {t(i, 0), t(i, 1), t(i, 2)}};
    EXPECT_GT(sim.neighbor_builds(), 2);
    return grains;
  };
  ThermoRow half_row, full_row;
  const auto half = run(NeighborListKind::Half, half_row);
  const auto full = run(NeighborListKind::Full, full_row);
  ASSERT_EQ(half.size(), full.size());
  double f_max = 0, t_max = 0, df = 0, dt = 0, dx = 0;
  for (const auto& [id, g] : full)
    for (int d = 0; d < 3; ++d) {
      const Grain& h = half.at(id);
      f_max = std::max(f_max, std::abs(g.f[d]));
      t_max = std::max(t_max, std::abs(g.t[d]));
      df = std::max(df, std::abs(h.f[d] - g.f[d]));
      dt = std::max(dt, std::abs(h.t[d] - g.t[d]));
      dx = std::max(dx, std::abs(h.x[d] - g.x[d]));
    }
  std::cout << "  half vs full after 100 steps: max |dF| / max |F| = " << df / f_max
            << ", max |dT| / max |T| = " << dt / t_max << ", max |dx| = " << dx << " d\n";
  EXPECT_GT(t_max, 0.0) << "the benchmark has friction and spin";
  EXPECT_LT(df, 1e-9 * f_max);
  EXPECT_LT(dt, 1e-9 * t_max);
  EXPECT_LT(dx, 1e-12);
  EXPECT_EQ(half_row.contacts, full_row.contacts);
  EXPECT_EQ(half_row.grain_contacts, full_row.grain_contacts);
}

}  // namespace bagnold::test
