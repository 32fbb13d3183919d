// The energy budget (run.energy_budget; kernels/EnergyBudget.hpp), against:
//  - an isolated head-on Model L collision: the normal dashpot's loss equals the kinetic energy
//    lost, (1 - e^2) of it, e = exp(-gamma_n t_col / 2) (analytic);
//  - a block (no rotation) sliding to rest on a frozen base, a flat wall and a frozen sphere of
//    radius 50: the frictional loss equals mu F_n times the sliding distance, and so the whole
//    kinetic energy it started with (work-energy theorem);
//  - a small chute: (KE + elastic) - its start - W_gravity + losses - sources stays at zero to an
//    error that falls as dt^2 for Model L: each step books the forces its two half-kicks apply,
//    so the booking and the integrator differ by O(dt^3) a step, and by O(dt^2) at the few steps
//    where a contact's damping force jumps in or out (its O(dt) error is in the trajectory, the
//    restitution of test_collisions.cpp, not in the budget of it); as dt^(3/2) for Model H (below).
//    It grows far past that bound when the forces, the torques or u_t are made wrong (the
//    mutants) or a loss is left out of the sum.
#include <algorithm>
#include <vector>

#include "CollisionHarness.hpp"
#include "engine/BuildInitialState.hpp"

namespace bagnold::test {

template <class T>
class EnergyBudget : public ::testing::Test {};
TYPED_TEST_SUITE(EnergyBudget, Backends, BackendName);

namespace {

double kinetic(const ThermoRow& r) { return r.ke_trans + r.ke_rot; }

// The closure relative to the energy the contacts took in: what the tests bound.
double relative_closure(const BudgetRow& b) { return std::abs(b.closure) / std::max(b.losses(), 1e-300); }

}  // namespace

TYPED_TEST(EnergyBudget, HeadOnCollisionLosesOneMinusRestitutionSquared) {
  const double gamma_n = 50.0, kn = 2e5, meff = 0.5 * kMass;
  const double t_col = M_PI / std::sqrt(kn / meff - 0.25 * gamma_n * gamma_n);
  const double e = std::exp(-0.5 * gamma_n * t_col);
  for (double steps_per_collision : {50.0, 500.0}) {
    Scene scene = plain_scene(kn, gamma_n, 0.0);
    scene.run.energy_budget = true;
    scene.run.dt = t_col / steps_per_collision;
    scene.run.skin = 0.5;
    HostParticles p = empty_box(40, 40, 40);
    add_sphere(p, 1, {10.0, 20.0, 20.0}, {1.0, 0.0, 0.0});
    add_sphere(p, 2, {11.002, 20.0, 20.0}, {-1.0, 0.0, 0.0});
    Simulation<TypeParam> sim(scene, p);
    const double before = kinetic(sim.thermo());
    sim.run(static_cast<long>(3 * steps_per_collision));  // the pair has parted by then
    const ThermoRow r = sim.thermo();
    ASSERT_TRUE(r.has_budget);
    EXPECT_EQ(r.contacts, 0) << "the pair is apart again";
    const double lost = before - kinetic(r);
    // the analytic restitution within the collision tests' bound (CollisionHarness.hpp)
    const double de = verlet_bound(gamma_n, scene.run.dt, steps_per_collision);
    EXPECT_NEAR(r.budget.normal_damping / before, 1 - e * e, 2 * de) << "dt = t_col/" << steps_per_collision;
    // the dashpot's loss is the kinetic energy lost (no spring energy is left once apart)
    EXPECT_NEAR(r.budget.normal_damping, lost, 0.5 * de * before) << "dt = t_col/" << steps_per_collision;
    EXPECT_DOUBLE_EQ(r.budget.friction, 0.0);
    EXPECT_DOUBLE_EQ(r.budget.work_gravity, 0.0);
    EXPECT_LT(std::abs(r.budget.closure), de * before) << "dt = t_col/" << steps_per_collision;
  }
}

TYPED_TEST(EnergyBudget, SlidingBlockLosesMuFnTimesItsSlidingDistance) {
  const double mu = 0.5, kn = 2e5, v0 = 1.0;
  for (bool on_wall : {true, false}) {
    Scene scene = plain_scene(kn, 50.0, mu);
    scene.run.energy_budget = true;
    scene.contact.rotation = false;  // a block: it cannot roll
    scene.gravity = 1.0;
    scene.run.skin = 0.3;
    scene.run.rebuild_every = 200;
    const double sink = kMass / kn;  // the normal overlap at rest, m g / k_n
    const double centres = 50.5;     // on the sphere: the distance of the two centres
    HostParticles p = empty_box(220, 220, 150);
    if (on_wall) {
      scene.built = true;
      scene.base.kind = BaseKind::FlatWall;
      add_sphere(p, 1, {10.0, 110.0, 0.5 - sink}, {v0, 0.0, 0.0});
    } else {
      scene.particles.frozen_types = {2};
      add_sphere(p, 1, {110.0, 110.0, 50.0 + centres - sink}, {v0, 0.0, 0.0});
      add_sphere(p, 2, {110.0, 110.0, 50.0}, {0, 0, 0}, 100.0, 2);
    }
    Simulation<TypeParam> sim(scene, p);
    const double before = kinetic(sim.thermo());
    // mu times the normal force along the path: m g cos(phi) - m v^2 / R on the sphere (phi the
    // angle from its top), m g on the wall; it stops after about v0 / (mu g) = 2 time units
    auto block = [&]() {
      const HostParticles h = sim.to_host();
      const size_t k = std::find(h.gid.begin(), h.gid.end(), GlobalId(1)) - h.gid.begin();
      return std::array<double, 4>{h.x[k][0] + h.image[k][0] * 220.0, h.x[k][2], h.v[k][0], h.v[k][2]};
    };
    double reference = 0, path = 0;
    std::array<double, 4> at = block();
    for (int chunk = 0; chunk < 250; ++chunk) {
      sim.run(100);
      const std::array<double, 4> next = block();
      const double ds = std::hypot(next[0] - at[0], next[1] - at[1]);
      const double speed2 = 0.5 * (at[2] * at[2] + at[3] * at[3] + next[2] * next[2] + next[3] * next[3]);
      const double fn = on_wall ? kMass : kMass * (0.5 * (at[1] + next[1]) - 50.0) / centres - kMass * speed2 / centres;
      reference += mu * fn * ds;
      path += ds;
      at = next;
    }
    const ThermoRow r = sim.thermo();
    const char* base = on_wall ? "wall" : "sphere";
    EXPECT_NEAR(path, v0 * v0 / (2 * mu), 0.05) << base << ": it slid about v0^2 / (2 mu g)";
    EXPECT_LT(kinetic(r), 1e-5 * before) << base << ": it stopped (but for the undamped tangential spring's ringing)";
    EXPECT_NEAR(r.budget.friction, reference, 2e-3 * reference) << base;
    // work-energy: what it had, and what gravity gave it on the sphere's slope, went to friction
    EXPECT_NEAR(r.budget.friction, before + r.budget.work_gravity, 2e-3 * before) << base;
    EXPECT_LT(std::abs(r.budget.closure), 1e-6 * before) << base;
  }
}

namespace {

// A 6 x 6 x 6 Model L3 pile on a disordered monolayer at 26 degrees, falling from its lattice:
// many collisions, contacts opening and closing, rotation and sliding.
Scene chute_scene(ContactModel model, double dt) {
  Scene s = plain_scene(2e5, 50.0, 0.5);
  s.contact.model = model;
  s.built = true;
  s.gravity = 1.0;
  s.theta_degrees = 26.0;
  s.base.kind = BaseKind::DisorderedMonolayer;
  s.pile.length = 6;
  s.pile.width = 6;
  s.pile.height = 6;
  s.particles.frozen_types = {2};
  s.run.dt = dt;
  s.run.skin = 0.2;
  s.run.energy_budget = true;
  return s;
}

enum class Mutant { None, Forces, Torques, History };

// Runs `time` time units from the built state; a mutant scales each step's change of v by 1.05
// (forces 5 % too strong) or of w by 1.5 (a torque with a wrong lever arm), or lets u_t lose
// 0.1 % a step (a history update that leaks), as a wrong force, torque or history update would.
template <class ExecSpace>
BudgetRow chute_budget(ContactModel model, double dt, double time, Mutant mutant = Mutant::None) {
  const Scene scene = chute_scene(model, dt);
  const InitialState initial = build_initial_state<ExecSpace>(scene);
  Simulation<ExecSpace> sim(scene, initial.particles);
  const long steps = std::lround(time / dt);
  auto& p = sim.state().particles;
  for (long k = 0; k < steps; ++k) {
    if (mutant == Mutant::None) {
      sim.step();
      continue;
    }
    auto& view = mutant == Mutant::Torques ? p.omega : p.v;
    Kokkos::View<double* [3], Kokkos::HostSpace> old("old", view.extent(0));  // (a copy, also on the host)
    Kokkos::deep_copy(old, view);
    const int builds = sim.neighbor_builds();
    sim.step();
    if (mutant == Mutant::History) {
      auto shear = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().list.shear);
      for (size_t s = 0; s < shear.extent(0); ++s)
        for (int d = 0; d < 3; ++d) shear(s, d) *= 1 - 1e-3;
      Kokkos::deep_copy(sim.state().list.shear, shear);
      continue;
    }
    if (sim.neighbor_builds() != builds) continue;  // a rebuild sorts the rows: old and new differ in order
    const double factor = mutant == Mutant::Torques ? 1.5 : 1.05;
    auto now = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
    for (int i = 0; i < p.n_owned; ++i)
      for (int d = 0; d < 3; ++d) now(i, d) = old(i, d) + factor * (now(i, d) - old(i, d));
    Kokkos::deep_copy(view, now);
  }
  return sim.thermo().budget;
}

}  // namespace

TYPED_TEST(EnergyBudget, ChuteClosesAtSecondOrderInDtAndMutantsBreakIt) {
  const double time = 1.0;
  std::vector<double> error;
  for (double dt : {2e-4, 1e-4, 5e-5}) {
    const BudgetRow b = chute_budget<TypeParam>(ContactModel::L, dt, time);
    EXPECT_GT(b.losses(), 0.1 * b.work_gravity) << "the pile dissipates";
    EXPECT_GT(b.friction, 0.0);
    error.push_back(relative_closure(b));
  }
  std::printf("closure / losses at dt = 2e-4, 1e-4, 5e-5: %.3g %.3g %.3g\n", error[0], error[1], error[2]);
  // second order: halving dt quarters the error (at least a factor 3: where contacts start inside
  // their steps moves the error by some 25 % from one dt to the next)
  for (size_t k = 1; k < error.size(); ++k)
    EXPECT_LT(error[k], error[k - 1] / 3)
        << "dt halved " << k << " times: " << error[0] << " " << error[1] << " " << error[2];
  EXPECT_LT(error[1], 0.01) << "at the paper's dt = t_col/50, 1e-4";
  // each mutant at the finest dt, against three times its honest error there
  const double bound = 3 * error[2];
  for (Mutant m : {Mutant::Forces, Mutant::Torques, Mutant::History}) {
    const BudgetRow b = chute_budget<TypeParam>(ContactModel::L, 5e-5, time, m);
    std::printf("mutant %d: closure / losses %.3g\n", static_cast<int>(m), relative_closure(b));
    EXPECT_GT(relative_closure(b), 5 * bound) << "mutant " << static_cast<int>(m);
  }
  // Model H: order 3/2. Its damping force grows as sqrt(delta) where a contact starts, so the
  // force is not smooth there (F ~ t^(1/2)): O(dt^(3/2)) per contact. (f k_t u_t's stiffness change
  // is booked as source_hertz.)
  std::vector<double> hertz;
  for (double dt : {2e-4, 1e-4, 5e-5}) {
    const BudgetRow b = chute_budget<TypeParam>(ContactModel::H, dt, time);
    EXPECT_NE(b.hertz, 0.0);
    hertz.push_back(relative_closure(b));
  }
  std::printf("Model H: closure / losses at dt = 2e-4, 1e-4, 5e-5: %.3g %.3g %.3g\n", hertz[0], hertz[1], hertz[2]);
  for (size_t k = 1; k < hertz.size(); ++k)
    EXPECT_LT(hertz[k], hertz[k - 1] / 2)
        << hertz[0] << " " << hertz[1] << " " << hertz[2] << ": 2^(3/2) = 2.8 expected";
  EXPECT_LT(hertz[1], 0.01);
  // a loss left out of the sum
  BudgetRow b = chute_budget<TypeParam>(ContactModel::L, 5e-5, time);
  b.closure -= b.friction;
  EXPECT_GT(relative_closure(b), 5 * bound) << "without friction";
}

}  // namespace bagnold::test
