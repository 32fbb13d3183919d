// Binary collisions against analytic results:
//  - Model L head-on: restitution eps = exp(-gamma_n t_col / 2) and contact time
//    t_col = pi (k_n/m_eff - gamma_n^2/4)^(-1/2), for a moving pair (m_eff = m/2) and against a
//    frozen sphere (m_eff = m);
//  - Model H head-on, undamped: Hertz contact time t_c = 2.9432 delta_max / v (analytic integral);
//    damped: restitution and contact time against a fine RK4 integration of the same ODE;
//  - oblique impact on a frozen sphere, undamped, k_t/k_n = 2/7: against a frozen partner the
//    tangential oscillation (mass m / (1 + m R^2 / I) = 2m/7, stiffness 2 k_n / 7) has the same
//    period as the normal one, and F_t/F_n = (2/7) v_c/v_n stays constant while stuck. So the
//    contact sticks throughout and reverses the contact-point velocity (v_c' = -v_c) when
//    v_c/v_n < (7/2) mu; it slides throughout when v_c/v_n > 7 mu (the sliding impulse
//    mu * 2 m v_n changes v_c by 7 mu v_n), leaving v_t' = v_t - 2 mu v_n and spin 5 mu v_n / R.
#include "CollisionHarness.hpp"

namespace bagnold::test {

template <class T>
class Collisions : public ::testing::Test {};
TYPED_TEST_SUITE(Collisions, Backends, BackendName);

TYPED_TEST(Collisions, ModelLRestitutionAndContactTime) {
  for (bool frozen : {false, true}) {
    for (double gamma_n : {0.0, 50.0, 200.0}) {
      Scene scene = plain_scene(2e5, gamma_n, 0.0);
      const double meff = frozen ? kMass : 0.5 * kMass;
      const double t_col = M_PI / std::sqrt(2e5 / meff - 0.25 * gamma_n * gamma_n);
      const double eps = std::exp(-0.5 * gamma_n * t_col);
      // within verlet_bound (CollisionHarness.hpp): the damping jump's O(dt) and Verlet's O(dt^2)
      for (double steps_per_collision : {50.0, 500.0}) {
        scene.run.dt = t_col / steps_per_collision;
        const CollisionResult r = collide<TypeParam>(scene, 1.0, 0.0, frozen);
        EXPECT_NEAR(r.restitution, eps, verlet_bound(gamma_n, scene.run.dt, steps_per_collision))
            << "gamma_n=" << gamma_n << " frozen=" << frozen << " dt=t_col/" << steps_per_collision;
        EXPECT_NEAR(r.contact_time / t_col, 1.0, verlet_bound(gamma_n, scene.run.dt, steps_per_collision))
            << "gamma_n=" << gamma_n << " frozen=" << frozen << " dt=t_col/" << steps_per_collision;
      }
    }
  }
}

TYPED_TEST(Collisions, ModelHHertzContactTime) {
  // m_eff dd'' = -(k_n / sqrt(d)) delta^(3/2): delta_max = (5 m_eff v^2 sqrt(d) / (4 k_n))^(2/5),
  // t_c = 2 (delta_max / v) * integral_0^1 (1 - x^(5/2))^(-1/2) dx = 2.943255 delta_max / v.
  for (double v : {0.5, 2.0}) {
    Scene scene = plain_scene(2e5, 0.0, 0.0);
    scene.contact.model = ContactModel::H;
    const double meff = 0.5 * kMass, v_rel = 2 * v;
    const double delta_max = std::pow(5.0 * meff * v_rel * v_rel / (4.0 * 2e5), 0.4);
    const double t_hertz = 2.0 * 1.4716275 * delta_max / v_rel;
    scene.run.dt = t_hertz / 50;
    const CollisionResult r = collide<TypeParam>(scene, v, 0.0, false);
    EXPECT_NEAR(r.contact_time / t_hertz, 1.0, 1e-3) << "v=" << v;
    EXPECT_NEAR(r.restitution, 1.0, 1e-3) << "undamped Hertz contact is elastic";
  }
}

// Damped Model H has no closed form; the reference is the same head-on ODE,
// m_eff delta'' = -sqrt(delta/d) (k_n delta + gamma_n m_eff delta'), integrated by RK4 with
// 20 000 steps per contact. The force vanishes with delta, so dt = t_c/50 is second order.
TYPED_TEST(Collisions, ModelHDampedAgainstFineOdeIntegration) {
  const double kn = 2e5, gamma_n = 50.0, meff = 0.5 * kMass;
  for (double v : {0.5, 2.0}) {
    const double v_rel = 2 * v;
    auto accel = [&](double d, double dd) {
      return d > 0 ? -std::sqrt(d) * (kn * d + gamma_n * meff * dd) / meff : 0.0;
    };
    const double delta_max = std::pow(5.0 * meff * v_rel * v_rel / (4.0 * kn), 0.4);
    const double h = 2.943 * delta_max / v_rel / 20000;
    double d = 0, dd = v_rel, t = 0;
    do {  // RK4 on (delta, delta') until the overlap closes
      const double k1 = dd, l1 = accel(d, dd);
      const double k2 = dd + 0.5 * h * l1, l2 = accel(d + 0.5 * h * k1, k2);
      const double k3 = dd + 0.5 * h * l2, l3 = accel(d + 0.5 * h * k2, k3);
      const double k4 = dd + h * l3, l4 = accel(d + h * k3, k4);
      const double d_next = d + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      const double dd_next = dd + h / 6 * (l1 + 2 * l2 + 2 * l3 + l4);
      if (t > 0 && d_next <= 0) {
        t += h * d / (d - d_next);
        dd = dd_next;
        break;
      }
      d = d_next, dd = dd_next, t += h;
    } while (true);
    const double eps_ref = -dd / v_rel;
    Scene scene = plain_scene(kn, gamma_n, 0.0);
    scene.contact.model = ContactModel::H;
    scene.run.dt = t / 50;
    const CollisionResult r = collide<TypeParam>(scene, v, 0.0, false);
    EXPECT_LT(eps_ref, 0.99) << "the reference must be damped";
    EXPECT_NEAR(r.restitution, eps_ref, 1e-3) << "v=" << v;
    EXPECT_NEAR(r.contact_time / t, 1.0, 1e-3) << "v=" << v;
  }
}

// Oblique impact on a frozen sphere 1000 d across: locally a flat frictional wall, so the
// contact normal stays put while the grain slides. Analytic reference in the file header.
TYPED_TEST(Collisions, ObliqueImpactSticksOrSlides) {
  const double mu = 0.3, vn = 1.0, radius = 0.5, big = 1000.0;
  const double t_col = M_PI / std::sqrt(2e5 / kMass);
  for (HistoryUpdate update : {HistoryUpdate::Lammps, HistoryUpdate::Paper}) {
    for (double ratio :
         {0.5, 0.9, 6.0, 12.0}) {  // v_t / v_n: stick below (7/2) mu = 1.05, slide throughout above 7 mu = 2.1
      Scene scene = plain_scene(2e5, 0.0, mu);
      scene.contact.lever_arm = LeverArm::Radius;
      scene.contact.history_update = update;
      scene.particles.frozen_types = {2};
      scene.run.dt = t_col / 1000;
      // u_t ends with a whole step's increment although the contact ends inside the step: an
      // O(dt) error of about (pi/2) dt / t_col in the tangential impulse.
      const double tol = 2 * (M_PI / 2) / 1000;
      const double vt = ratio * vn;
      HostParticles p = empty_box(2500, 2500, 40);
      add_sphere(p, 2, {1250.0, 1250.0, 10.0}, {0, 0, 0}, big, 2);
      const double touch = 0.5 * (big + 1.0) + 1e-12;  // the contact starts with the first step
      add_sphere(p, 1, {1250.0 - touch, 1250.0, 10.0}, {vn, vt, 0.0});
      Simulation<TypeParam> sim(scene, p);
      while (sim.to_host().v[0][0] > 0 || sim.step_count() < 10) sim.run(10);
      sim.run(3000);  // well separated: velocities are final
      const HostParticles h = sim.to_host();
      const size_t a = h.gid[0] == 1 ? 0 : 1;
      const double vt_after = h.v[a][1];
      const double spin = h.omega[a][2];  // n = -x, sliding along +y: spin about -z
      const char* rule = update == HistoryUpdate::Lammps ? "lammps update" : "paper update";
      if (ratio < 3.5 * mu) {
        // sticking: the contact-point velocity v_y + R w_z reverses; v_y' = 3/7 v_t, w_z = -10/7 v_t / R
        EXPECT_NEAR(vt_after / vt, 3.0 / 7.0, tol) << rule << ", ratio " << ratio;
        EXPECT_NEAR(-spin * radius / vt, 10.0 / 7.0, tol) << rule << ", ratio " << ratio;
      } else {
        // sliding throughout: tangential impulse mu * 2 m v_n, spin 5 mu v_n / R
        EXPECT_NEAR((vt - vt_after) / (2 * mu * vn), 1.0, tol) << rule << ", ratio " << ratio;
        EXPECT_NEAR(-spin * radius / (5 * mu * vn), 1.0, tol) << rule << ", ratio " << ratio;
      }
      EXPECT_NEAR(-h.v[a][0] / vn, 1.0, tol) << "the normal part stays elastic";
    }
  }
}

// Proportional loading keeps k_t |u_t| = mu |F_n| while sliding; the paper's untruncated variant
// lets u_t grow on (here to several times that) and caps only the force, so a contact sliding
// throughout takes the same impulse either way (reference: the sliding analysis above).
TYPED_TEST(Collisions, UntruncatedHistoryGrowsPastTheCoulombLimit) {
  const double mu = 0.3, vn = 1.0, vt = 6.0, big = 1000.0, kn = 2e5;
  const double t_col = M_PI / std::sqrt(kn / kMass);
  for (bool truncate : {true, false}) {
    Scene scene = plain_scene(kn, 0.0, mu);
    scene.contact.lever_arm = LeverArm::Radius;
    scene.contact.history_update = HistoryUpdate::Lammps;
    scene.contact.truncate_history = truncate;
    scene.particles.frozen_types = {2};
    scene.run.dt = t_col / 1000;
    HostParticles p = empty_box(2500, 2500, 40);
    add_sphere(p, 2, {1250.0, 1250.0, 10.0}, {0, 0, 0}, big, 2);
    add_sphere(p, 1, {1250.0 - 0.5 * (big + 1.0) - 1e-12, 1250.0, 10.0}, {vn, vt, 0.0});
    Simulation<TypeParam> sim(scene, p);
    sim.run(500);  // half way through the contact
    const HostParticles h = sim.to_host();
    const size_t a = h.gid[0] == 1 ? 0 : 1, b = 1 - a;
    double r2 = 0;
    for (int d = 0; d < 3; ++d) r2 += (h.x[a][d] - h.x[b][d]) * (h.x[a][d] - h.x[b][d]);
    const double overlap = 0.5 * (big + 1.0) - std::sqrt(r2);
    ASSERT_GT(overlap, 0.0);
    const auto u = contact_history(sim, 1, 2);
    const double spring = scene.contact.kt() * std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    const double limit = mu * kn * overlap;
    if (truncate)
      EXPECT_NEAR(spring / limit, 1.0, 1e-9) << "proportional loading holds k_t|u_t| at mu|F_n|";
    else
      EXPECT_GT(spring / limit, 4.0) << "untruncated u_t keeps growing while the force is capped";
    while (sim.to_host().v[a][0] > 0) sim.run(10);
    sim.run(3000);
    const HostParticles end = sim.to_host();
    EXPECT_NEAR((vt - end.v[a][1]) / (2 * mu * vn), 1.0, 2 * (M_PI / 2) / 1000) << "truncate=" << truncate;
  }
}

// The paper's lever arm r_ij/2 equals R up to the overlap, delta/d ~ 2e-3 here (reference: the
// LAMMPS-convention result for the same equal-sphere impact).
TYPED_TEST(Collisions, PaperLeverArmAgreesWithRadiusForEqualSpheres) {
  std::array<double, 3> w[2];
  int k = 0;
  for (LeverArm lever : {LeverArm::Radius, LeverArm::HalfDistance}) {
    Scene scene = plain_scene(2e5, 0.0, 0.3);
    scene.contact.lever_arm = lever;
    scene.run.dt = M_PI / std::sqrt(2e5 / kMass) / 200;
    w[k++] = collide<TypeParam>(scene, 1.0, 0.5, true).w_after;
  }
  EXPECT_GT(std::abs(w[0][2]), 0.5);
  EXPECT_NEAR(w[1][2] / w[0][2], 1.0, 5e-3);
}

}  // namespace bagnold::test
