// Scenes and protocols (issue 3): built bases and piles, 2D, tilt schedules, regime detection.
// Host-only suites (BuiltPiles, TiltSchedules, RegimeMonitors) check geometry and logic against
// exact counts and brute-force distances; the typed suites run real simulations on every backend.
#include <algorithm>
#include <deque>
#include <random>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <unistd.h>
#include <sstream>

#include "engine/BuildInitialState.hpp"
#include "analysis/FlowRegime.hpp"
#include "TestHarness.hpp"
#include "run/TiltSchedule.hpp"

namespace bagnold::test {

namespace fs = std::filesystem;

namespace {

// A scene from TOML text, through the real parser.
Scene scene_from(const std::string& text, const std::string& name = "scene.toml") {
  const fs::path dir = fs::temp_directory_path() / ("bagnold-scenes-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path file = dir / name;
  std::ofstream(file) << text;
  return load_scene(file.string());
}

double min_distance(const HostParticles& p, const Box& box, int type_a, int type_b,
                    double* ratio_to_contact = nullptr) {
  double best = 1e300, best_ratio = 1e300;
  for (size_t i = 0; i < p.size(); ++i)
    for (size_t j = i + 1; j < p.size(); ++j) {
      if (!((p.type[i] == type_a && p.type[j] == type_b) || (p.type[i] == type_b && p.type[j] == type_a))) continue;
      const double r = std::sqrt(minimum_image_distance2(box, p.x[i], p.x[j]));
      best = std::min(best, r);
      best_ratio = std::min(best_ratio, r / (p.radius[i] + p.radius[j]));
    }
  if (ratio_to_contact) *ratio_to_contact = best_ratio;
  return best;
}

long count_type(const HostParticles& p, int type) { return std::count(p.type.begin(), p.type.end(), type); }

const char* kPile3D = R"(dimension = 3
[base]
kind = "row"
[pile]
length = 10
width = 5
height = 7.3
occupancy = 0.8
[gravity]
theta = 20
)";

}  // namespace

// ---------------------------------------------------------------- host-only: geometry
TEST(BuiltPiles, DilutedSimpleCubicHasTheRequestedCountHeightAndNoOverlap) {
  const Scene scene = scene_from(kPile3D);
  SceneRandom random(7);
  HostParticles p = lattice_base(scene, BaseKind::Row, 1.0, random);
  EXPECT_EQ(p.size(), 50u) << "a 10 x 5 square lattice of touching unit spheres";
  const BaseReport base = describe_base(scene, p, "row");
  add_lattice_pile(scene, base.top, random, p);
  const long n = count_type(p, 1);
  EXPECT_EQ(n, std::lround(7.3 * 50)) << "N = H A / d^2";
  EXPECT_NEAR(n / 50.0, 7.3, 0.01) << "H = N d^2 / A";
  EXPECT_GE(min_distance(p, p.box, 1, 1), 1.02 - 1e-12) << "lattice spacing 1.02 d: no two grains touch";
  double ratio = 0;
  min_distance(p, p.box, 1, 2, &ratio);
  EXPECT_GT(ratio, 1.0) << "no pile grain overlaps the base";
  // dilution: N grains spread over ceil(N / (0.8 sites per layer)) layers of 9 x 4 sites
  std::map<long, int> layers;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == 1) layers[std::lround(p.x[i][2] * 1000)]++;
  EXPECT_EQ(static_cast<long>(layers.size()), static_cast<long>(std::ceil(n / (0.8 * 9 * 4))));
  for (size_t i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.frozen[i], p.type[i] == 2 ? 1 : 0);
    EXPECT_DOUBLE_EQ(p.mass[i], 1.0) << "unit diameter, unit mass";
  }
}

TEST(BuiltPiles, GrainsKeyAndSeededVelocities) {
  std::string text = kPile3D;
  text.replace(text.find("height = 7.3"), 12, "grains = 1234\nvelocity_spread = 0.1");
  const Scene scene = scene_from(text);
  SceneRandom random(3);
  HostParticles p = lattice_base(scene, BaseKind::Row, 1.0, random);
  add_lattice_pile(scene, 1.0, random, p);
  EXPECT_EQ(count_type(p, 1), 1234);
  double sum = 0, sum2 = 0;
  long k = 0;
  for (size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == 1)
      for (int d = 0; d < 3; ++d) sum += p.v[i][d], sum2 += p.v[i][d] * p.v[i][d], ++k;
  // 3702 normal samples of standard deviation 0.1: the sample std is within 5 % (about 4 sigma)
  EXPECT_NEAR(std::sqrt(sum2 / k - (sum / k) * (sum / k)), 0.1, 0.005);
  EXPECT_NEAR(sum / k, 0.0, 0.01);
  SceneRandom again(3);
  HostParticles q = lattice_base(scene, BaseKind::Row, 1.0, again);
  add_lattice_pile(scene, 1.0, again, q);
  EXPECT_EQ(p.x, q.x) << "the same seed gives the same pile";
  EXPECT_EQ(p.v, q.v);
}

TEST(BuiltPiles, TwoDimensionalRowBaseAndTriangularPile) {
  const Scene scene = scene_from("dimension = 2\n[pile]\nlength = 100\nheight = 20\n[gravity]\ntheta = 20\n");
  EXPECT_EQ(scene.base.kind, BaseKind::Row);
  EXPECT_DOUBLE_EQ(scene.base.diameter, 2.0) << "the paper's 2D base: spheres of diameter 2d";
  SceneRandom random(1);
  HostParticles p = lattice_base(scene, scene.base.kind, scene.base.diameter, random);
  EXPECT_EQ(p.size(), 50u) << "50 base grains for L = 100 d (the paper)";
  const BaseReport base = describe_base(scene, p, "row");
  EXPECT_DOUBLE_EQ(base.top, 1.0);
  EXPECT_DOUBLE_EQ(base.coverage, 1.0);
  add_lattice_pile(scene, base.top, random, p);
  EXPECT_EQ(count_type(p, 1), 2000) << "N = H L / d";
  for (size_t i = 0; i < p.size(); ++i) EXPECT_EQ(p.x[i][1], 0.0) << "2D grains lie in y = 0";
  EXPECT_GE(min_distance(p, p.box, 1, 1), 1.02 - 1e-12);
  double ratio = 0;
  min_distance(p, p.box, 1, 2, &ratio);
  EXPECT_GT(ratio, 1.0);
  EXPECT_FALSE(p.box.periodic[1]);
}

TEST(BuiltPiles, DisorderedMonolayerHasNoOverlapAndNoHoleAGrainFallsThrough) {
  for (int dim : {2, 3}) {
    const std::string text = dim == 3 ? "dimension = 3\n[base]\nkind = \"disordered_monolayer\"\ncoverage = "
                                        "0.4\n[pile]\nlength = 12\nwidth = 8\nheight = 2\n"
                                      : "dimension = 2\n[base]\nkind = \"disordered_monolayer\"\ncoverage = "
                                        "0.5\n[pile]\nlength = 40\nheight = 2\n";
    const Scene scene = scene_from(text);
    SceneRandom random(11);
    const HostParticles p = lattice_base(scene, scene.base.kind, scene.base.diameter, random);
    const BaseReport r = describe_base(scene, p, "disordered_monolayer");
    EXPECT_GE(r.coverage, scene.base.coverage) << dim << "D";
    EXPECT_GE(min_distance(p, p.box, 2, 2), 1.0 - 1e-12) << dim << "D: base grains do not overlap";
    // brute force on a fine grid: every point of the plane is closer than d to some base centre
    const double lx = scene.pile.length, ly = dim == 3 ? scene.pile.width : 0.0;
    double widest = 0;
    for (double x = 0; x < lx; x += 0.02)
      for (double y = 0; y <= ly; y += 0.02) {
        double best = 1e300;
        for (size_t i = 0; i < p.size(); ++i) {
          double dx = x - p.x[i][0], dy = y - p.x[i][1];
          dx -= lx * std::round(dx / lx);
          if (dim == 3) dy -= ly * std::round(dy / ly);
          best = std::min(best, dx * dx + dy * dy);
        }
        widest = std::max(widest, best);
      }
    EXPECT_LT(std::sqrt(widest), 1.0) << dim << "D: a hole a unit grain could pass";
  }
}

// ---------------------------------------------------------------- host-only: tilt schedules
namespace {
TiltSegment hold(double theta, double duration, TiltSegment::Until until = TiltSegment::Until::Time) {
  TiltSegment g;
  g.kind = TiltSegment::Kind::Hold;
  g.theta = theta;
  g.duration = duration;
  g.until = until;
  return g;
}
TiltSegment ramp(double to, double duration, double rate = 0, double from = NAN) {
  TiltSegment g;
  g.kind = TiltSegment::Kind::Ramp;
  g.theta = to;
  g.duration = duration;
  g.rate = rate;
  g.from = from;
  return g;
}
SteadySettings fast_window() {
  SteadySettings s;
  s.window = 5.0;
  return s;
}
}  // namespace

TEST(TiltSchedules, HoldThenLinearRampThenHold) {
  RegimeMonitor monitor(fast_window());
  TiltSchedule tilt({hold(30, 10), ramp(20, 5), hold(20, 100)}, 30);
  std::map<double, double> expected = {{0, 30}, {5, 30}, {10, 30}, {11, 28}, {12.5, 25}, {14, 22}, {15, 20}, {50, 20}};
  for (double t = 0; t <= 50 + 1e-9; t += 0.5) {
    const double theta = tilt.update(t, monitor);
    const auto it = expected.find(t);
    if (it != expected.end()) EXPECT_NEAR(theta, it->second, 1e-12) << "t = " << t;
  }
  EXPECT_FALSE(tilt.finished());
  EXPECT_NEAR(tilt.update(120, monitor), 20, 0);
  EXPECT_TRUE(tilt.finished());
}

TEST(TiltSchedules, RampByRateFromAStartAngleStopsWhenTheFlowStarts) {
  RegimeMonitor monitor(fast_window());
  TiltSchedule tilt({ramp(35, 0, 0.5, 15), hold(20, 10)}, 20);
  EXPECT_NEAR(tilt.update(0, monitor), 15, 1e-12);
  EXPECT_NEAR(tilt.update(4, monitor), 17, 1e-12) << "15 + 0.5 x 4";
  TiltSegment until_flowing = ramp(35, 0, 0.5, 15);
  until_flowing.until = TiltSegment::Until::Flowing;
  TiltSchedule flow({until_flowing, hold(20, 10)}, 20);
  RegimeMonitor m(fast_window());
  double theta = 0;
  for (double t = 0; t < 6 + 1e-9; t += 0.5) {
    theta = flow.update(t, m);
    m.add({t, t >= 6 ? 1.0 : 0.0, 1.0});  // the pile is seen flowing from t = 6 on
  }
  theta = flow.update(6.5, m);
  EXPECT_NEAR(theta, 20, 1e-12) << "the ramp ended when the flow started; the next hold is at 20";
  bool found = false;
  for (const std::string& e : flow.events())
    found |= e.find("t = 6.5: theta 18 -> 18 (flow started)") != std::string::npos;
  EXPECT_TRUE(found)
      << "the flow sampled at t = 6 stops the ramp at the next update, at the angle it had (15 + 0.5 x 6)";
}

// A model pile with hysteresis: it stops below 21.5 degrees and restarts only above 23.5.
TEST(TiltSchedules, HysteresisScanRecordsStopAndFlowAngles) {
  TiltSegment scan;
  scan.kind = TiltSegment::Kind::Scan;
  scan.theta = 24;
  scan.step = 1;
  scan.duration = 10;
  scan.lowest = 10;
  scan.highest = 30;
  RegimeMonitor monitor(fast_window());
  TiltSchedule tilt({scan}, 24);
  bool flowing = true;
  double t = 0;
  for (; t < 400 && !tilt.finished(); t += 0.1) {
    const double theta = tilt.update(t, monitor);
    if (flowing && theta < 21.5) flowing = false;
    if (!flowing && theta > 23.5) flowing = true;
    monitor.add({t, flowing ? 1.0 : 1e-9, 1.0});
  }
  EXPECT_TRUE(tilt.finished());
  EXPECT_DOUBLE_EQ(tilt.theta_stop(), 21.0);
  EXPECT_DOUBLE_EQ(tilt.theta_flow(), 24.0);
}

// ---------------------------------------------------------------- host-only: regime monitor
namespace {
// A series of the kinetic energy per grain, one sample per 0.1 time units, with seeded noise:
// independent Gaussian (correlation = 0) or AR(1) with that many samples' correlation time.
struct Series {
  std::mt19937_64 rng;
  std::normal_distribution<double> normal{0.0, 1.0};
  double correlation, state = 0;
  explicit Series(std::uint64_t seed, double correlation_samples = 0) : rng(seed), correlation(correlation_samples) {}
  double noise() {
    if (correlation <= 0) return normal(rng);
    const double a = std::exp(-1.0 / correlation);
    return state = a * state + std::sqrt(1 - a * a) * normal(rng);
  }
};
template <class Ke, class Height>
RegimeMonitor judge_series(Ke ke, Height height, double until, std::uint64_t seed, double noise, SteadySettings s) {
  RegimeMonitor m(s);
  Series n(seed);
  for (double t = 0; t <= until + 1e-9; t += 0.1) m.add({t, ke(t) * (1 + noise * n.noise()), height(t)});
  return m;
}
double flat_height(double) { return 1.0; }
}  // namespace

// The trend's error comes from the scatter of block means, so it stays right for correlated
// samples. Reference: the spread of the fitted slopes over 400 independent series of a known
// line plus AR(1) noise (correlation time 5 samples, blocks of 50): their standard deviation
// must match the mean reported error, and the mean slope the true one.
TEST(RegimeMonitors, TrendErrorMatchesTheSpreadOfSlopesForCorrelatedNoise) {
  const double window = 50, slope = 0.01;
  std::vector<double> slopes;
  double errors = 0;
  for (std::uint64_t seed = 1; seed <= 400; ++seed) {
    Series n(seed, 5.0);
    std::deque<FlowSample> samples;
    for (double t = 0; t <= window + 1e-9; t += 0.1) samples.push_back({t, 1.0 + slope * t + 0.05 * n.noise(), 1.0});
    const Trend trend = kinetic_energy_trend(samples, window, window, 10);
    ASSERT_TRUE(trend.valid);
    slopes.push_back(trend.slope);
    errors += trend.error;
  }
  double mean = 0, var = 0;
  for (double b : slopes) mean += b / slopes.size();
  for (double b : slopes) var += (b - mean) * (b - mean) / (slopes.size() - 1);
  const double spread = std::sqrt(var), reported = errors / slopes.size();
  EXPECT_NEAR(mean, slope, 3 * spread / std::sqrt(400.0)) << "the fit is unbiased";
  EXPECT_GT(reported / spread, 0.8) << "reported " << reported << ", spread " << spread;
  EXPECT_LT(reported / spread, 1.25) << "reported " << reported << ", spread " << spread;
}

// Pure noise about a constant: the trend test's false alarms stay near its stated rate (3 errors:
// about 2 % for a t statistic with 8 degrees of freedom), so a steady flow is judged steady.
TEST(RegimeMonitors, NoiseAboutAPlateauIsSteady) {
  SteadySettings s;
  s.window = 10.0;
  int steady = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed)
    steady += judge_series([](double) { return 2.0; }, flat_height, 30, seed, 0.03, s).regime() == FlowRegime::Steady;
  EXPECT_GE(steady, 188) << "of 200 plateaus with 3 % noise";
}

TEST(RegimeMonitors, StoppingAcceleratingRelaxingAndLiftingOff) {
  SteadySettings s;
  s.window = 5.0;
  // exponential decay: stops once a whole window lies below stopped_ke = 1e-5 (t > ln(1e5) + 5)
  const RegimeMonitor stops = judge_series([](double t) { return std::exp(-t); }, flat_height, 20, 1, 0.01, s);
  EXPECT_EQ(stops.regime(), FlowRegime::NoFlow) << stops.reason();
  EXPECT_EQ(judge_series([](double t) { return std::exp(-t); }, flat_height, 14, 1, 0.01, s).regime(),
            FlowRegime::Transient)
      << "not yet a whole window below";
  // KE growing like t^2 (a constant acceleration): a significant, growing trend in every window,
  // unstable after three of them
  const RegimeMonitor accelerates = judge_series([](double t) { return 1 + t * t; }, flat_height, 16, 1, 0.01, s);
  EXPECT_EQ(accelerates.regime(), FlowRegime::Unstable) << accelerates.reason();
  EXPECT_NE(judge_series([](double t) { return 1 + t * t; }, flat_height, 12, 1, 0.01, s).regime(),
            FlowRegime::Unstable)
      << "only two windows yet";
  // a slow approach to a plateau (time constant 6 windows): grows by more than 5 % per window,
  // but by significantly less each window: still relaxing, neither steady nor unstable
  const RegimeMonitor relaxing =
      judge_series([](double t) { return 10.0 - 9.0 * std::exp(-t / 30.0); }, flat_height, 20, 1, 0.01, s);
  EXPECT_EQ(relaxing.regime(), FlowRegime::Transient) << relaxing.reason();
  // a drift of 3 % per window, inside the tolerance but significant against 0.5 % noise: the
  // trend test alone keeps it from being called steady (the two-halves test did)
  const RegimeMonitor drifting =
      judge_series([](double t) { return 2.0 * (1 + 0.006 * t); }, flat_height, 20, 1, 0.005, s);
  EXPECT_EQ(drifting.regime(), FlowRegime::Transient) << drifting.reason();
  EXPECT_GT(drifting.trend().slope, 3 * drifting.trend().error);
  // steady KE but the pile's centre of mass doubles its height: lifting off
  const RegimeMonitor lifts =
      judge_series([](double) { return 1.0; }, [](double t) { return 1.0 + 0.1 * t; }, 20, 1, 0.01, s);
  EXPECT_EQ(lifts.regime(), FlowRegime::Unstable) << lifts.reason();
  // slowly decelerating but far from rest: neither steady nor stopped
  EXPECT_EQ(judge_series([](double t) { return 10.0 / (1 + 0.1 * t); }, flat_height, 20, 1, 0.01, s).regime(),
            FlowRegime::Transient);
}

// ---------------------------------------------------------------- typed: real simulations
template <class T>
class BuiltScenes : public ::testing::Test {};
TYPED_TEST_SUITE(BuiltScenes, Backends, BackendName);

// Reference: random close packing of equal spheres is 0.64 (Scott & Kilgour 1969: 0.637;
// O'Hern et al. 2003: 0.64); a frictionless pour settles close to it.
TYPED_TEST(BuiltScenes, RandomPackingBaseIsCloseToRandomClosePackingAndAbout1point2Thick) {
  const Scene scene = scene_from("dimension = 3\n[particles]\nseed = 4\n[pile]\nlength = 8\nwidth = 8\nheight = 2\n");
  ASSERT_EQ(scene.base.kind, BaseKind::RandomPacking);
  const InitialState s = build_initial_state<TypeParam>(scene);
  EXPECT_GT(s.base.settle_steps, 0);
  EXPECT_NEAR(s.base.areal_fraction, 0.64, 0.02) << "mean areal fraction of cuts through the slab";
  EXPECT_GT(s.base.thickness, 1.1) << "centres fill the 1.2 d slice";
  EXPECT_LE(s.base.thickness, 1.2);
  EXPECT_NEAR(s.base.top, s.base.thickness + 0.5, 0.1);
  double ratio = 0;
  min_distance(s.particles, s.particles.box, 2, 2, &ratio);
  EXPECT_GT(ratio, 0.995) << "a settled packing: overlaps well under 1 %";
  min_distance(s.particles, s.particles.box, 1, 2, &ratio);
  EXPECT_GT(ratio, 1.0);
  EXPECT_EQ(count_type(s.particles, 1), 128);
  // a base grain's mass is 1, the pile sits above the base
  for (size_t i = 0; i < s.particles.size(); ++i)
    if (s.particles.type[i] == 1) EXPECT_GT(s.particles.x[i][2], s.base.top + 0.5);
}

// 2D (reference: exact invariants): the kernels instantiated for dimension 2 never move a grain
// out of y = 0, never give it v_y, and spin it only about y, for 1e5 steps of real flow.
TYPED_TEST(BuiltScenes, TwoDimensionalInvariantsHoldExactlyFor100000Steps) {
  const Scene scene = scene_from(
      "dimension = 2\n[pile]\nlength = 20\nheight = 5\nvelocity_spread = 0.2\n[gravity]\ntheta = "
      "26\n[contact]\ngamma_n = 33.5\n");
  const InitialState s = build_initial_state<TypeParam>(scene);
  Simulation<TypeParam> sim(scene, s.particles);
  sim.run(100000);
  const HostParticles h = sim.to_host();
  long moving = 0;
  for (size_t i = 0; i < h.size(); ++i) {
    ASSERT_EQ(h.x[i][1], 0.0) << "grain " << h.gid[i];
    ASSERT_EQ(h.v[i][1], 0.0) << "grain " << h.gid[i];
    ASSERT_EQ(h.omega[i][0], 0.0) << "grain " << h.gid[i];
    ASSERT_EQ(h.omega[i][2], 0.0) << "grain " << h.gid[i];
    if (!h.frozen[i] && std::abs(h.omega[i][1]) > 1e-3) ++moving;
  }
  EXPECT_GT(moving, 50) << "the pile really flowed (and spun) at 26 degrees";
  const ThermoRow t = sim.thermo();
  EXPECT_GT(t.ke_trans, 0.0);
}

// Reference: analytic, the spinning ball put down on a table. Friction conserves the angular
// momentum about the contact point, I w0 = (I + m R^2) w_f, so the grain ends up rolling at
// v_f = k / (1 + k) w0 R with k = I / (m R^2): 2/7 w0 R for the paper's projected spheres
// (k = 2/5), 1/3 w0 R for discs (k = 1/2). The "table" is a frozen grain of diameter 2000.
// Both lever conventions: R_i (LAMMPS) and the paper's r_ij/2, which for a grain on a huge one
// must be generalised (r_ij R_i/(R_i + R_j)): plain r_ij/2 would be a lever of 500.
TYPED_TEST(BuiltScenes, TwoDimensionalMomentOfInertiaSphereOrDisc) {
  for (LeverArm lever : {LeverArm::Radius, LeverArm::HalfDistance})
    for (double k : {0.4, 0.5}) {
      HostParticles p;
      p.box.lo[0] = -50, p.box.hi[0] = 50;
      p.box.lo[1] = -0.5, p.box.hi[1] = 0.5;
      p.box.lo[2] = -2001, p.box.hi[2] = 10;
      p.box.periodic[0] = p.box.periodic[1] = p.box.periodic[2] = false;
      add_sphere(p, 2, {0.0, 0.0, -1000.0}, {0, 0, 0}, 2000.0, 2);
      const double overlap = 1.0 * 1.0 / 2e5;  // resting: k_n delta = m g with m = 1
      add_sphere(p, 1, {0.0, 0.0, 0.5 - overlap});
      p.mass.back() = 1.0;
      const double w0 = 2.0;  // w0 R = 1
      p.omega.back() = {0.0, w0, 0.0};
      Scene scene = plain_scene(2e5, 50.0, 0.5);
      scene.dimension = 2;
      scene.run.inertia_factor = k;
      scene.contact.lever_arm = lever;
      scene.particles.frozen_types = {2};
      scene.gravity = 1.0;
      scene.theta_degrees = 0.0;
      Simulation<TypeParam> sim(scene, p);
      sim.run(15000);  // slipping ends after k/(1+k) w0 R / (mu g) < 0.7 time units
      const HostParticles h = sim.to_host();
      size_t i = h.gid[0] == 1 ? 0 : 1;
      const double v = h.v[i][0], w = h.omega[i][1];
      EXPECT_NEAR(v, k / (1 + k) * w0 * 0.5, 0.01 * k / (1 + k))
          << "k = " << k << ", lever " << static_cast<int>(lever);
      // rolling, w R = v, up to the stick oscillation of the undamped tangential spring (gamma_t = 0)
      EXPECT_NEAR(0.5 * w, v, 0.02 * v) << "k = " << k;
    }
}

// Regimes of real (short) runs through `bagnold run`: a pile at 12 degrees stops, one at 40
// degrees accelerates. Reference: the paper's Fig. 2 (no flow far below theta_r ~ 20 degrees,
// unstable far above theta_max ~ 26 degrees) on a small 3D pile.
TYPED_TEST(BuiltScenes, LowAngleStopsAndSteepAngleAccelerates) {
  std::string backend = TypeParam::name();
  std::transform(backend.begin(), backend.end(), backend.begin(), ::tolower);
  const fs::path dir = fs::temp_directory_path() / ("bagnold-regimes-" + std::to_string(::getpid()) + backend);
  fs::create_directories(dir);
  auto run_at = [&](double theta, const std::string& stop_when, long steps) {
    const fs::path out = dir / ("theta" + std::to_string(static_cast<int>(theta)));
    std::ofstream(dir / "scene.toml") << "dimension = 3\n[base]\nkind = \"disordered_monolayer\"\ncoverage = 0.45\n"
                                      << "[pile]\nlength = 6\nwidth = 6\nheight = 6\n[gravity]\ntheta = " << theta
                                      << "\n"
                                      << "[steady]\nwindow = 4.0\nstop_when = \"" << stop_when << "\"\n"
                                      << "[run]\nsteps = " << steps << "\nthermo_every = 200\n[output]\ndir = \""
                                      << out.string() << "\"\ndump_final = false\n";
    const std::string cmd = std::string(BAGNOLD_EXECUTABLE) + " run " + (dir / "scene.toml").string() +
                            " --no-progress --backend " + backend + " > " + (dir / "log.txt").string() + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    std::map<std::string, std::string> summary;
    std::ifstream in(out / "summary.txt");
    for (std::string line; std::getline(in, line);) {
      const size_t colon = line.find(": ");
      if (colon != std::string::npos) summary[line.substr(0, colon)] = line.substr(colon + 2);
    }
    return summary;
  };
  auto low = run_at(12, "stopped", 400000);
  EXPECT_EQ(low["regime"], "no_flow") << low["regime_reason"];
  EXPECT_NE(low["ended"].find("stop_when"), std::string::npos) << "the run stops on its own once at rest";
  // The lattice collapses for 6 time units, then accelerates. By 25 time units the verdict by
  // acceleration (three growing windows) is within the pile's chaos: a rounding-level change of the
  // contact arithmetic turned seed 1 from "unstable" to "transient" there, while seeds 2 to 4 stay
  // "unstable"; by 40 time units every one of seeds 1 to 5 has lifted off (centre of mass up by 60 %).
  auto steep = run_at(40, "never", 400000);
  EXPECT_EQ(steep["regime"], "unstable") << steep["regime_reason"];
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- typed: the flat frictional wall
// Reference: analytic, as for a frozen partner sphere (test_collisions.cpp) with m_eff = m:
// Model L restitution exp(-gamma_n t_col / 2), t_col = pi (k_n/m - gamma_n^2/4)^(-1/2); an undamped
// oblique impact that slides throughout gets the impulse mu 2 m v_n: v_t' = v_t - 2 mu v_n and
// spin 5 mu v_n / R (I = 2/5 m R^2), the lever arm being R.
template <class T>
class FlatWall : public ::testing::Test {};
TYPED_TEST_SUITE(FlatWall, Backends, BackendName);

namespace {
template <class ExecSpace>
HostParticles bounce_on_wall(double gamma_n, double mu, double vn, double vt, double* contact_time, double dt = 1e-4) {
  HostParticles p;
  p.box.lo[0] = p.box.lo[1] = 0, p.box.hi[0] = p.box.hi[1] = 10, p.box.lo[2] = -1, p.box.hi[2] = 10;
  add_sphere(p, 1, {5.0, 5.0, 0.502}, {vt, 0.0, -vn});
  p.mass.back() = 1.0;
  Scene scene = plain_scene(2e5, gamma_n, mu);
  scene.built = true;
  scene.base.kind = BaseKind::FlatWall;
  scene.run.skin = 0.5;
  scene.run.dt = dt;
  Simulation<ExecSpace> sim(scene, p);
  double t_start = -1, t_end = -1, prev = 0.5 - sim.to_host().x[0][2];
  for (long k = 1; k < 1000000 && t_end < 0; ++k) {
    sim.step();
    const double now = 0.5 - sim.to_host().x[0][2];
    if (prev <= 0 && now > 0) t_start = sim.time() - scene.run.dt * now / (now - prev);
    if (prev > 0 && now <= 0) t_end = sim.time() - scene.run.dt * now / (now - prev);
    prev = now;
  }
  sim.run(5);
  *contact_time = t_end - t_start;
  return sim.to_host();
}
}  // namespace

TYPED_TEST(FlatWall, NormalRestitutionAndContactTimeOfModelL) {
  for (double gamma_n : {0.0, 50.0}) {
    const double t_col = M_PI / std::sqrt(2e5 / 1.0 - 0.25 * gamma_n * gamma_n);
    for (double steps_per_collision : {50.0, 500.0}) {
      // error bound as in Collisions.ModelLRestitutionAndContactTime: the damping force's jump
      // inside a step (gamma_n dt / 2) plus twice velocity-Verlet's phase error
      const double dt = t_col / steps_per_collision;
      const double tolerance = 0.5 * gamma_n * dt + 2 * std::pow(M_PI / steps_per_collision, 2) / 24;
      double tc = 0;
      const HostParticles h = bounce_on_wall<TypeParam>(gamma_n, 0.0, 1.0, 0.0, &tc, dt);
      EXPECT_NEAR(tc / t_col, 1.0, tolerance) << "gamma_n = " << gamma_n << ", dt = t_col/" << steps_per_collision;
      EXPECT_NEAR(h.v[0][2], std::exp(-0.5 * gamma_n * t_col), tolerance) << "gamma_n = " << gamma_n;
    }
  }
}

TYPED_TEST(FlatWall, ObliqueImpactSlidesWithTheCoulombImpulse) {
  const double mu = 0.1, vn = 1.0, vt = 2.0;  // v_t / v_n = 2 > 7 mu: slides throughout
  double tc = 0;
  const HostParticles h = bounce_on_wall<TypeParam>(0.0, mu, vn, vt, &tc);
  EXPECT_NEAR(h.v[0][2], vn, 1e-3) << "elastic normal rebound";
  EXPECT_NEAR(h.v[0][0], vt - 2.0 * mu * vn, 2e-3);
  EXPECT_NEAR(h.omega[0][1], 5.0 * mu * vn / 0.5, 1e-2) << "spin about y, rolling sense";
}

// Tangential damping (gamma_t > 0) against the analytic sticking impact. The wall's normal is
// fixed, so while the Coulomb cap does not bind, the contact point's tangential displacement u
// obeys m_t u'' = -k_t u - gamma_t m u' (Silbert's F_t = -k_t u_t - gamma_t m_eff v_t, m_eff = m
// against the wall), with m_t = m without rotation and m_t = m / (1 + m R^2 / I) = 2 m / 7 with it.
// From u(0) = 0, u'(0) = v_t at the first touch, its slip velocity t later is
//   u'(t) = v_t exp(-b t) [cos(w t) - (b / w) sin(w t)],  b = gamma_t m / (2 m_t), w = sqrt(k_t / m_t - b^2).
// It is compared inside the contact only, up to 0.9 t_col: the normal force, dashpot included,
// falls through zero shortly before the grains part (at an overlap of gamma_n m v_n / k_n), and
// there the cap binds whatever mu is.
TYPED_TEST(FlatWall, TangentialDampingOfAStickingImpactIsAnalytic) {
  const double kn = 2e5, gamma_n = 50.0, m = 1.0, radius = 0.5, kt = 2.0 / 7.0 * kn, mu = 100.0;
  const double t_col = M_PI / std::sqrt(kn / m - 0.25 * gamma_n * gamma_n);
  const double vn = 1.0, vt = 0.2;
  for (bool rotation : {false, true})
    for (double ratio : {0.0, 1.0, 3.0}) {
      const double m_t = rotation ? 2.0 * m / 7.0 : m;
      const double b = ratio * gamma_n * m / (2.0 * m_t), w = std::sqrt(kt / m_t - b * b);
      auto expected = [&](double t) { return std::exp(-b * t) * (std::cos(w * t) - b / w * std::sin(w * t)); };
      for (double steps_per_collision : {200.0, 2000.0}) {
        // The error bound: u_t starts at the first step that finds the overlap, up to dt after the
        // touch, so u is ahead by up to v_t dt, which rings at up to w0 v_t dt (w0 = sqrt(k_t / m_t));
        // each dashpot lags its velocity by half a step ((gamma_n + 2 b) dt / 2); and
        // velocity-Verlet's phase error (pi / steps)^2 / 24 for each of the two oscillators.
        const double dt = t_col / steps_per_collision;
        const double tolerance =
            (std::sqrt(kt / m_t) + 0.5 * (gamma_n + 2.0 * b)) * dt + 2.0 * std::pow(M_PI / steps_per_collision, 2) / 24;
        double largest = 0;
        HostParticles p;
        p.box.lo[0] = p.box.lo[1] = 0, p.box.hi[0] = p.box.hi[1] = 10, p.box.lo[2] = -1, p.box.hi[2] = 10;
        add_sphere(p, 1, {5.0, 5.0, radius + 0.002}, {vt, 0.0, -vn});
        p.mass.back() = m;
        Scene scene = plain_scene(kn, gamma_n, mu);
        scene.contact.gamma_t_over_gamma_n = ratio;
        scene.contact.rotation = rotation;
        scene.built = true;
        scene.base.kind = BaseKind::FlatWall;
        scene.run.skin = 0.5;
        scene.run.dt = dt;
        Simulation<TypeParam> sim(scene, p);
        double t_start = -1, prev = radius - sim.to_host().x[0][2];
        int compared = 0;
        for (long k = 1; k < 100000; ++k) {
          sim.step();
          const HostParticles h = sim.to_host();
          const double now = radius - h.x[0][2];
          if (prev <= 0 && now > 0) t_start = sim.time() - dt * now / (now - prev);
          prev = now;
          if (t_start < 0) continue;
          const double t = sim.time() - t_start;
          if (t > 0.9 * t_col) break;
          const double slip = h.v[0][0] - radius * h.omega[0][1];  // the contact point's velocity along x
          largest = std::max(largest, std::abs(slip / vt - expected(t)));
          ++compared;
          if (!rotation) ASSERT_EQ(h.omega[0][1], 0.0);
        }
        EXPECT_GT(compared, 0.85 * steps_per_collision);
        EXPECT_LT(largest, tolerance) << "rotation " << rotation << ", gamma_t / gamma_n = " << ratio << ", dt = t_col/"
                                      << steps_per_collision;
      }
      // the damping is resolved: at 3 gamma_n it changes the slip by far more than the tolerance
      if (ratio == 3.0) EXPECT_GT(std::abs(expected(0.5 * t_col) - std::cos(std::sqrt(kt / m_t) * 0.5 * t_col)), 0.1);
    }
}

TYPED_TEST(FlatWall, APileSettlesOnTheWallAndNoGrainGoesThrough) {
  const Scene scene = scene_from("dimension = 2\n[base]\nkind = \"flat_wall\"\n[pile]\nlength = 20\nheight = 4\n");
  const InitialState s = build_initial_state<TypeParam>(scene);
  EXPECT_EQ(s.base.grains, 0);
  Simulation<TypeParam> sim(scene, s.particles);
  sim.run(30000);
  const HostParticles h = sim.to_host();
  double lowest = 1e300;
  for (size_t i = 0; i < h.size(); ++i) lowest = std::min(lowest, h.x[i][2]);
  EXPECT_GT(lowest, 0.5 - 1e-3) << "resting on z = 0 with overlaps of about m g / k_n";
  EXPECT_LT(lowest, 0.5) << "some grain touches the wall";
}

}  // namespace bagnold::test
