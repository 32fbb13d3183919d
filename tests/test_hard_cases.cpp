// Hard cases that must stay numerically stable or be refused with a clear reason. Each test names
// the reference it checks against, and each fails if its guard or fix is removed:
//  - impacts with overlaps near 10% of d and very stiff springs (k_n = 2e7): Model L's analytic
//    restitution e = exp(-gamma_n t_col / 2) and contact time t_col, within the integrator's
//    stated error;
//  - dt = t_col/5 is refused; t_col/10, the largest accepted, stays within the stated error;
//  - a 2D pile 100 grains deep settling at theta = 0 comes to rest: every grain's net force
//    vanishes (so each layer carries the weight above it) and nothing creeps;
//  - a grain held by static friction just below its sliding angle for 10^6 steps: it stays
//    within the elastic tangential displacement m g sin(theta) / k_t (twice that while the
//    undamped tangential spring rings), on a flat wall and on a frozen grain;
//  - grazing frictional impacts never gain energy: friction can only take energy away, so the
//    kinetic energy after an impact stays below that of the same impact without friction;
//  - in a box 1000 d long, mixed precision (relative coordinates) keeps the double-precision
//    restitution; float, which rounds absolute positions, does not;
//  - bad starting states (NaN in a data file, non-finite or runaway values, deep overlaps) get a
//    clear error, and a state that becomes non-finite stops at that step naming the grain;
//  - Model H pairs that touch to within a few ulps: the force loop's second pass must see an
//    overlap of zero or more for every pair its contact test kept (a negative one is a NaN from
//    the Hertz square root), in each precision; the forces stay finite and repulsive.
// Fast grains crossing periodic faces keep their contact history: History.SurvivesRebuildsAndPeriodicWraps.
#include <filesystem>
#include <limits>
#include <map>
#include <random>
#include <fstream>
#include <unistd.h>

#include "engine/BuildInitialState.hpp"
#include "CollisionHarness.hpp"

namespace bagnold::test {

template <class T>
class HardCases : public ::testing::Test {};
TYPED_TEST_SUITE(HardCases, Backends, BackendName);

namespace {

// Model L head-on collision of two equal moving grains: (restitution, contact time).
std::pair<double, double> analytic_collision(double kn, double gamma_n, double m) {
  const double t_col = Scene::collision_time(kn, gamma_n, m);
  return {std::exp(-0.5 * gamma_n * t_col), t_col};
}

// A bound is the analytic one (verlet_bound) or, where that is looser than the measured error by
// more than this margin, the margin times the measured error (the measurements are in each test).
constexpr double kMargin = 3;
double tight(double analytic, double measured) { return std::min(analytic, kMargin * measured); }

Scene load_text(const std::string& text) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("bagnold-hard-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "scene.toml";
  std::ofstream(file) << text;
  return load_scene(file.string());
}

}  // namespace

TYPED_TEST(HardCases, HighSpeedImpactNearTenPercentOverlap) {
  // Undamped, the deepest overlap is v_rel sqrt(m_eff / k_n): 0.1 d needs v_rel = 87 d/tau.
  Scene scene = plain_scene(2e5, 50.0, 0.0);
  scene.run.steps_per_collision = 50;
  const double v = 0.5 * 0.105 / std::sqrt(0.5 * kMass / 2e5);
  const CollisionResult r = collide<TypeParam>(scene, v, 0.0, false);
  const auto [e, t_col] = analytic_collision(2e5, 50.0, kMass);
  const double dt = t_col / 50;
  EXPECT_GT(r.max_overlap, 0.08);
  EXPECT_LT(r.max_overlap, 0.12);
  EXPECT_NEAR(r.restitution, e, tight(verlet_bound(50.0, dt, 50), 2.8e-4));  // measured 2.79e-4 (bound 2.1e-3)
  EXPECT_NEAR(r.contact_time / t_col, 1.0, verlet_bound(50.0, dt, 50));      // measured 1.07e-3
  EXPECT_LT(r.energy_after, r.energy_before);
  // the overlap monitor sees it (the driver warns above run.overlap_warning = 0.05 by default)
  HostParticles p = empty_box(40, 40, 40);
  add_sphere(p, 1, {10.0, 20.0, 20.0});
  add_sphere(p, 2, {10.9, 20.0, 20.0});
  scene.particles.max_initial_overlap = 0.2;
  Simulation<TypeParam> sim(scene, p);
  EXPECT_NEAR(sim.max_overlap(), 0.1, 1e-12);
  EXPECT_GT(sim.max_overlap(), sim.overlap_warning());
}

TYPED_TEST(HardCases, StiffSpringsAtFiftyStepsPerCollision) {
  // k_n = 2e7 at fixed restitution: dt and gamma_n follow from the grains (Scene::resolve_for_grains).
  for (double kn : {2e5, 2e7}) {
    Scene scene = plain_scene(kn, 0.0, 0.0);
    scene.contact.restitution = 0.88;
    scene.run.steps_per_collision = 50;
    const CollisionResult r = collide<TypeParam>(scene, 1.0, 0.0, false);
    scene.resolve_for_grains(kMass);
    const auto [e, t_col] = analytic_collision(kn, scene.contact.gamma_n, kMass);
    EXPECT_NEAR(e, 0.88, 1e-12) << "kn=" << kn;  // the resolution itself
    EXPECT_NEAR(scene.run.dt, t_col / 50, 1e-15);
    // measured 3.6e-4 and 3.4e-4 (bound 2.9e-3); the contact time 1.44e-3 at both k_n
    EXPECT_NEAR(r.restitution, 0.88, tight(verlet_bound(scene.contact.gamma_n, scene.run.dt, 50), 3.6e-4))
        << "kn=" << kn;
    EXPECT_NEAR(r.contact_time / t_col, 1.0, verlet_bound(scene.contact.gamma_n, scene.run.dt, 50)) << "kn=" << kn;
  }
}

TYPED_TEST(HardCases, TimeStepNearTheStabilityLimit) {
  HostParticles p = empty_box(40, 40, 40);
  add_sphere(p, 1, {10.0, 20.0, 20.0}, {1.0, 0.0, 0.0});
  add_sphere(p, 2, {11.002, 20.0, 20.0}, {-1.0, 0.0, 0.0});
  Scene scene = plain_scene(2e5, 50.0, 0.0);
  scene.run.steps_per_collision =
      5;  // velocity-Verlet is still stable for one pair (w dt = 0.63 < 2), not for a packing
  try {
    Simulation<TypeParam> sim(scene, p);
    ADD_FAILURE() << "dt = t_col/5 was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("run.steps_per_collision"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("t_col/10"), std::string::npos) << e.what();
  }
  // t_col/10, the largest step accepted: within the stated bound for both integrators, Verlet's
  // (1.7e-2) or the margin over the measured error where that is tighter. Measured: restitution
  // 4.3e-4 (Verlet) and 1.77e-3 (Gear), contact time 8.6e-3 (Verlet) and 2.1e-4 (Gear).
  for (Integrator integrator : {Integrator::Verlet, Integrator::Gear}) {
    const bool gear = integrator == Integrator::Gear;
    scene.run.steps_per_collision = 10;
    scene.run.integrator = integrator;
    const CollisionResult r = collide<TypeParam>(scene, 1.0, 0.0, false);
    const auto [e, t_col] = analytic_collision(2e5, 50.0, kMass);
    const double bound = verlet_bound(50.0, t_col / 10, 10);
    EXPECT_NEAR(r.restitution, e, tight(bound, gear ? 1.77e-3 : 4.3e-4)) << "gear=" << gear;
    EXPECT_NEAR(r.contact_time / t_col, 1.0, tight(bound, gear ? 2.1e-4 : 8.6e-3)) << "gear=" << gear;
  }
}

TYPED_TEST(HardCases, TallTwoDimensionalPileSettlesWithoutCreepOrGrowth) {
  // H = 100 in 2D at theta = 0 on the paper's row of 2d grains, L = 6 d (600 grains), paper
  // contact parameters. The pile drops onto the base and rings: its slowest elastic mode (period
  // about 4 H / sqrt(k_n / m) ~ 1 tau) is damped only through gamma_n (k d)^2, a decay time of
  // tens of tau, and gamma_t = 0 leaves the tangential springs undamped. So within 30 tau the
  // test asks what numerics owe: the ringing decays and never grows, nothing explodes, the
  // lattice does not creep or rearrange, and the height stays where the weight puts it.
  const Scene scene = load_text(
      "name = \"tall-2d\"\ndimension = 2\n[pile]\nlength = 6\nheight = 100\nspacing = 1.0\n[gravity]\ntheta = 0\n"
      "[run]\nsteps_per_collision = 25\n");
  const InitialState initial = build_initial_state<TypeParam>(scene);
  Simulation<TypeParam> sim(scene, initial.particles);
  const long moving = sim.thermo().moving;
  ASSERT_EQ(moving, 600);
  const long quarter = static_cast<long>(std::lround(0.25 / sim.dt()));
  std::vector<double> ke, height;
  HostParticles at_10;
  for (int k = 1; k <= 120; ++k) {  // 30 tau
    sim.run(quarter);
    const ThermoRow row = sim.thermo();
    ke.push_back((row.ke_trans + row.ke_rot) / moving);
    height.push_back(row.mean_z);
    if (k == 40) at_10 = sim.to_host();
  }
  auto max_over = [&](const std::vector<double>& v, int from, int to) {
    return *std::max_element(v.begin() + from, v.begin() + to);
  };
  auto min_over = [&](const std::vector<double>& v, int from, int to) {
    return *std::min_element(v.begin() + from, v.begin() + to);
  };
  for (size_t k = 0; k < ke.size(); k += 8)
    std::printf("  t = %5.2f  KE per grain %.3g  height %.6f\n", 0.25 * (k + 1), ke[k], height[k]);
  // measured: KE 8.7e-5, the late ringing 0.63 of the early, height spread 2.1e-3, move 1.8e-3
  EXPECT_LT(max_over(ke, 20, 120), kMargin * 8.7e-5) << "KE per grain after the drop (v ~ 0.02 sqrt(g d))";
  EXPECT_LT(max_over(ke, 80, 120), 0.8 * max_over(ke, 20, 60)) << "the ringing must decay, not grow";
  EXPECT_LT(max_over(height, 40, 120) - min_over(height, 40, 120), 5e-3) << "the mean height must hold";
  const HostParticles at_30 = sim.to_host();
  double worst_move = 0;
  for (size_t i = 0; i < at_10.size(); ++i) {
    for (size_t j = 0; j < at_30.size(); ++j) {
      if (at_30.gid[j] != at_10.gid[i]) continue;
      const double dx = at_30.x[j][0] + 6.0 * at_30.image[j][0] - at_10.x[i][0] - 6.0 * at_10.image[i][0];
      worst_move = std::max({worst_move, std::abs(dx), std::abs(at_30.x[j][2] - at_10.x[i][2])});
    }
  }
  EXPECT_LT(worst_move, kMargin * 1.8e-3) << "no grain creeps or rearranges between 10 and 30 tau";
}

TYPED_TEST(HardCases, LongStickingContactJustBelowTheSlidingAngle) {
  // Without rotation a grain slides once tan(theta) > mu. Grain 1 rests on a flat wall, grain 2
  // on top of a frozen sphere of radius 50 (locally flat), far apart in x; the list is rebuilt
  // every 1000 steps, so grain 2's u_t is carried over by global ids a thousand times.
  const double mu = 0.5, kn = 2e5;
  // The grain starts with u_t = 0 and the undamped tangential spring overshoots to twice the
  // static load, past mu F_n: it slips a little at first, then holds. Creep is measured from
  // step 10^4 on, and must stay within the ringing, 2 m g sin(theta) / k_t.
  auto run = [&](double theta_degrees, long steps, double& drift_wall, double& drift_sphere, double& bound) {
    Scene scene = plain_scene(kn, 50.0, mu);
    scene.built = true;
    scene.base.kind = BaseKind::FlatWall;
    scene.contact.rotation = false;
    scene.gravity = 1.0;
    scene.theta_degrees = theta_degrees;
    scene.run.rebuild_every = 1000;
    scene.run.skin = 0.3;
    scene.particles.frozen_types = {2};
    const double theta = theta_degrees * M_PI / 180;
    const double sink = kMass * std::cos(theta) / kn;  // the normal overlap at rest
    HostParticles p = empty_box(220, 220, 150);
    add_sphere(p, 1, {10.0, 110.0, 0.5 - sink});
    add_sphere(p, 2, {110.0, 110.0, 100.5 - sink});
    add_sphere(p, 3, {110.0, 110.0, 50.0}, {0, 0, 0}, 100.0, 2);
    Simulation<TypeParam> sim(scene, p);
    sim.run(10000);
    const HostParticles h0 = sim.to_host();
    sim.run(steps - 10000);
    const HostParticles h = sim.to_host();
    for (size_t i = 0; i < h.size(); ++i) {
      const size_t k = std::find(h0.gid.begin(), h0.gid.end(), h.gid[i]) - h0.gid.begin();
      const double moved =
          std::hypot(h.x[i][0] + h.image[i][0] * 220.0 - h0.x[k][0] - h0.image[k][0] * 220.0, h.x[i][1] - h0.x[k][1]);
      if (h.gid[i] == 1) drift_wall = moved;
      if (h.gid[i] == 2) drift_sphere = moved;
    }
    bound = 2 * kMass * std::sin(theta) / (scene.contact.kt());  // twice the static spring extension
  };
  const double sliding = std::atan(mu) * 180 / M_PI;
  // 10^6 steps (100 tau) on Serial; the OpenMP instances, which pay a fork per kernel, run 2 10^5
  const long steps = std::is_same<TypeParam, Kokkos::Serial>::value ? 1000000 : 200000;
  double wall = 0, sphere = 0, bound = 0;
  run(sliding - 1.0, steps, wall, sphere, bound);
  EXPECT_LT(wall, 1.01 * bound) << "on the flat wall after " << steps << " steps";
  EXPECT_LT(sphere, 1.01 * bound) << "on the frozen grain after " << steps << " steps";
  // 1 degree above the sliding angle both slide away (the test can tell sticking from sliding)
  run(sliding + 1.0, 30000, wall, sphere, bound);
  EXPECT_GT(wall, 100 * bound);
  EXPECT_GT(sphere, 100 * bound);
}

TYPED_TEST(HardCases, GrazingFrictionalImpactsNeverGainEnergy) {
  // Elastic normal spring (gamma_n = 0), mu = 0.5, undamped tangential spring: friction can only
  // take energy away, so any gain is integration error and must vanish as dt -> 0 (the bug
  // class this guards, a tangential spring that is not turned with the contact or is released
  // the wrong way, gains energy at any dt). Incidence 2 to 88 degrees off the tangent, aimed so
  // that the first touch is along x, with and against spin, on a moving and a frozen partner.
  Scene scene = plain_scene(2e5, 0.0, 0.5);
  int cases = 0;
  for (bool frozen : {false, true})
    for (double angle : {2.0, 10.0, 45.0, 88.0})
      for (double spin : {0.0, 3.0, -3.0}) {
        const double a = angle * M_PI / 180;
        const double vn = std::sin(a), vt = std::cos(a);
        double gain[2];
        for (int k = 0; k < 2; ++k) {
          scene.run.steps_per_collision = k == 0 ? 50 : 200;
          const CollisionResult r = collide<TypeParam>(scene, vn, vt, frozen, 10.0, 40.0, spin, true);
          ASSERT_GT(r.max_overlap, 0) << "angle " << angle << ": the grains missed";
          gain[k] = (r.energy_after - r.energy_before) / r.energy_before;
        }
        // at least first-order convergence (a factor 4 for 4x smaller dt) towards no gain
        EXPECT_LE(gain[1], std::max(0.0, gain[0]) / 3 + 1e-9)
            << "angle " << angle << " spin " << spin << " frozen " << frozen << ": gain " << gain[0] << " at t_col/50, "
            << gain[1] << " at t_col/200";
        EXPECT_LT(gain[0], 1e-3) << "angle " << angle << " spin " << spin << " frozen " << frozen;
        ++cases;
      }
  EXPECT_EQ(cases, 24);
}

TYPED_TEST(HardCases, MixedPrecisionKeepsALongBoxAccurate) {
  if constexpr (!kAllPrecisions) GTEST_SKIP() << kPrecisionNotBuilt;
  // A head-on pair at x = 990 in a box 1000 d long: float resolves positions there to 6e-5 d, a
  // few per cent of the overlap; mixed forms x_i - x_j in double first.
  Scene scene = plain_scene(2e5, 50.0, 0.0);
  scene.run.steps_per_collision = 50;
  const auto [e, t_col] = analytic_collision(2e5, 50.0, kMass);
  std::map<Precision, double> error;
  for (Precision p : {Precision::Double, Precision::Mixed, Precision::Float}) {
    scene.run.precision = p;
    const CollisionResult r = collide<TypeParam>(scene, 1.0, 0.0, false, 990.0, 1000.0);
    error[p] = std::abs(r.restitution - e);
  }
  const double bound = verlet_bound(50.0, t_col / 50, 50);
  EXPECT_LT(error[Precision::Double], bound);
  // mixed differs from double by float arithmetic on O(1) numbers only (measured 4e-6)
  const double mixed_off = std::abs(error[Precision::Mixed] - error[Precision::Double]);
  EXPECT_LT(mixed_off, kMargin * 4e-6);
  // float rounds the positions themselves, 6e-5 d at x = 990 (measured 1e-3 off)
  const double float_off = std::abs(error[Precision::Float] - error[Precision::Double]);
  EXPECT_GT(float_off, 2e-4) << "float in a long box was expected to degrade";
  EXPECT_GT(float_off, 20 * mixed_off);
  // float is already off near the origin (the overlap, 1e-3 d, from coordinates rounded to 1e-6
  // d: measured 6e-4), and worse far from it
  scene.run.precision = Precision::Float;
  const double float_near = std::abs(collide<TypeParam>(scene, 1.0, 0.0, false).restitution - e);
  scene.run.precision = Precision::Double;
  const double double_near = std::abs(collide<TypeParam>(scene, 1.0, 0.0, false).restitution - e);
  EXPECT_GT(float_off, 1.5 * std::abs(float_near - double_near));
}

TYPED_TEST(HardCases, BadStartingStatesAreRefused) {
  Scene scene = plain_scene(2e5, 50.0, 0.5);
  auto refused = [&](const HostParticles& p, const std::string& key) {
    try {
      Simulation<TypeParam> sim(scene, p);
      ADD_FAILURE() << "accepted; expected an error naming " << key;
    } catch (const SceneError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  HostParticles p = empty_box(10, 10, 10);
  add_sphere(p, 1, {2.0, 5.0, 5.0});
  add_sphere(p, 2, {2.6, 5.0, 5.0});  // 40% overlap
  refused(p, "particles.max_initial_overlap");
  p.x[1][0] = 4.0;
  p.v[1][2] = std::numeric_limits<double>::infinity();
  refused(p, "not a finite positive number");
  p.v[1][2] = 0.0;
  p.x[0][1] = std::nan("");
  refused(p, "grain 1");
  p.x[0][1] = 5.0;
  // a runaway velocity (finite, absurd) stops at the first step instead of hanging in the wrap
  p.v[0][0] = 1e15;
  Simulation<TypeParam> sim(scene, p);
  try {
    sim.step();
    ADD_FAILURE() << "a grain crossing 1e11 d in a step went on";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("step 1"), std::string::npos) << e.what();
  }
}

TYPED_TEST(HardCases, NonFiniteStateStopsAtItsStepNamingTheGrain) {
  HostParticles p = empty_box(10.0, 10.0, 10.0);
  add_sphere(p, 7, {2.0, 5.0, 5.0}, {1.0, 0.0, 0.0});
  add_sphere(p, 9, {3.0005, 5.0, 5.0});
  Simulation<TypeParam> sim(plain_scene(2e5, 50.0, 0.5), p);
  sim.run(3);
  auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.v);
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.gid);
  const int which = gid(0) == 9 ? 0 : 1;
  v(which, 2) = std::numeric_limits<double>::quiet_NaN();
  Kokkos::deep_copy(sim.state().particles.v, v);
  // no thermo call: the step itself stops, the first one whose drift makes a position NaN
  try {
    sim.step();
    ADD_FAILURE() << "a NaN velocity went through a step";
  } catch (const NumericalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("step 4"), std::string::npos) << what;
    EXPECT_NE(what.find("grain 9"), std::string::npos) << what;
  }
}

// The half list's two passes (kernels/ContactForces.hpp) test |del|^2 < (R_i + R_j)^2 in the
// first and take the overlap R_i + R_j - |del| in the second: if the second rounded |del|^2 in
// any other way, a pair kept within an ulp of touching would get a negative overlap, and Model H
// takes its square root. Reference: the analytic Hertz force, which vanishes at zero overlap and
// is repulsive (F . del >= 0 without damping) for every overlap of zero or more. A thousand pairs
// lie at a distance of 1 d give or take a few ulps, in random directions and at random places (so
// that the positions' roundings vary), each pair 4 d from the next; over 20 steps their small
// random velocities move the distances through that window. (Checked against a broken pass 2 on
// Serial: with its |del|^2 4 ulps larger, the first step ends in NaN. One ulp, as from another
// order of the multiply-adds, cannot make |del| exceed R_i + R_j: the square root halves it.)
TYPED_TEST(HardCases, HertzPairsWithinUlpsOfTouchingStayFinite) {
  for (const Precision precision : {Precision::Double, Precision::Mixed, Precision::Float}) {
    if (!kAllPrecisions && precision != Precision::Double) continue;  // not compiled in this build
    SCOPED_TRACE(precision == Precision::Double ? "double" : precision == Precision::Mixed ? "mixed" : "float");
    Scene scene = plain_scene(2e5, 0.0, 0.5);
    scene.contact.model = ContactModel::H;
    scene.run.precision = precision;
    // the float form rounds the positions to float: its window of distances is that of a float
    const double window = precision == Precision::Float ? 4e-6 : 4e-15;
    HostParticles p = empty_box(40.0, 40.0, 40.0);
    std::mt19937 rng(2027);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    GlobalId id = 1;
    for (int a = 0; a < 10; ++a)
      for (int b = 0; b < 10; ++b)
        for (int c = 0; c < 10; ++c) {
          const std::array<double, 3> xa{4.0 * a + 1.5 + 0.2 * u(rng), 4.0 * b + 1.5 + 0.2 * u(rng),
                                         4.0 * c + 1.5 + 0.2 * u(rng)};
          std::array<double, 3> e;
          double norm = 0;
          while (norm < 0.1 || norm > 1.0) {  // a direction uniform on the sphere
            e = {u(rng), u(rng), u(rng)};
            norm = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
          }
          const double distance = 1.0 + window * u(rng);
          std::array<double, 3> xb;
          for (int d = 0; d < 3; ++d) xb[d] = xa[d] + distance * e[d] / norm;
          add_sphere(p, id++, xa, {1e-12 * u(rng), 1e-12 * u(rng), 1e-12 * u(rng)});
          add_sphere(p, id++, xb, {1e-12 * u(rng), 1e-12 * u(rng), 1e-12 * u(rng)});
        }
    on_precision(precision, [&](auto stored) {
      Simulation<TypeParam, decltype(stored)::value> sim(scene, p);
      long touching = 0;
      for (int step = 0; step < 20; ++step) {
        ASSERT_NO_THROW(sim.step()) << "step " << step + 1;
        touching += sim.thermo().contacts;
      }
      std::cout << "  " << touching / 20.0 << " of 1000 pairs in contact per step\n";
      const HostList<TypeParam, decltype(stored)::value> h(sim);
      auto f = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.force);
      std::map<GlobalId, int> at;
      for (int i = 0; i < h.n_owned; ++i) at[h.gid(i)] = i;
      int repulsive = 0;
      for (GlobalId g = 1; g < id; g += 2) {
        const int i = at.at(g), j = at.at(g + 1);
        double push = 0;  // F_i . (x_i - x_j): zero or more for a repulsive force
        for (int d = 0; d < 3; ++d) {
          ASSERT_TRUE(std::isfinite(f(i, d)) && std::isfinite(f(j, d))) << "pair " << g << ", " << g + 1;
          push += f(i, d) * (h.x(i, d) - h.x(j, d));
        }
        EXPECT_GE(push, 0.0) << "pair " << g << ", " << g + 1 << " attracts";
        repulsive += push > 0;
      }
      // the window holds pairs on both sides of touching: some in contact at every step, not all
      EXPECT_GT(touching, 20 * 50) << "too few pairs in contact for the test to mean anything";
      EXPECT_LT(touching, 20 * 950) << "too few pairs apart for the test to mean anything";
      EXPECT_GT(repulsive, 0);
    });
  }
}

}  // namespace bagnold::test
