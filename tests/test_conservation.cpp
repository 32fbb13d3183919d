// Frictionless, undamped, no gravity (reference: conservation laws and time reversibility of
// velocity-Verlet): a dense gas of spheres in a fully periodic box.
//  - total momentum is conserved to rounding (forces are pairwise antisymmetric);
//  - total energy (kinetic + elastic) fluctuates at O(dt^2): halving dt divides the error by ~4;
//  - running N steps, reversing all velocities and running N steps again returns to the start.
#include <iostream>
#include <random>

#include "TestHarness.hpp"

namespace bagnold::test {

template <class T>
class Conservation : public ::testing::Test {};
TYPED_TEST_SUITE(Conservation, Backends, BackendName);

namespace {

HostParticles gas(ContactModel, unsigned seed) {
  HostParticles p = empty_box(8.0, 8.0, 8.0, true);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  GlobalId id = 1;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 6; ++k)
        add_sphere(p, id++, {1.33 * i + 0.3, 1.33 * j + 0.3, 1.33 * k + 0.3}, {g(rng), g(rng), g(rng)});
  return p;
}

struct Totals {
  double energy = 0;
  std::array<double, 3> momentum{};
  double momentum_scale = 0;
};

Totals totals(const HostParticles& h, const Scene& scene) {
  Totals t;
  for (size_t i = 0; i < h.size(); ++i) {
    for (int d = 0; d < 3; ++d) {
      t.energy += 0.5 * h.mass[i] * h.v[i][d] * h.v[i][d];
      t.momentum[d] += h.mass[i] * h.v[i][d];
      t.momentum_scale += h.mass[i] * std::abs(h.v[i][d]);
    }
    for (size_t j = i + 1; j < h.size(); ++j) {
      double r2 = 0;
      for (int d = 0; d < 3; ++d) {
        double dx = h.x[i][d] - h.x[j][d];
        dx -= h.box.length(d) * std::round(dx / h.box.length(d));
        r2 += dx * dx;
      }
      const double overlap = h.radius[i] + h.radius[j] - std::sqrt(r2);
      if (overlap <= 0) continue;
      const double kn = scene.contact.kn;
      t.energy += scene.contact.model == ContactModel::L ? 0.5 * kn * overlap * overlap
                                                         : 0.4 * kn * std::pow(overlap, 2.5);  // d = 1
    }
  }
  return t;
}

template <class ExecSpace>
double energy_error(ContactModel model, double dt, double time) {
  Scene scene = plain_scene(2e4, 0.0, 0.0);
  scene.contact.model = model;
  scene.run.dt = dt;
  const HostParticles start = gas(model, 5);
  Simulation<ExecSpace> sim(scene, start);
  const Totals t0 = totals(sim.to_host(), scene);
  double worst = 0;
  const long steps = static_cast<long>(time / dt + 0.5);
  for (long k = 0; k < steps; k += 10) {
    sim.run(10);
    const Totals t = totals(sim.to_host(), scene);
    worst = std::max(worst, std::abs(t.energy - t0.energy) / t0.energy);
    for (int d = 0; d < 3; ++d) EXPECT_NEAR(t.momentum[d], t0.momentum[d], 1e-12 * t0.momentum_scale);
  }
  return worst;
}

}  // namespace

TYPED_TEST(Conservation, EnergyAndMomentumAtSecondOrder) {
  for (ContactModel model : {ContactModel::L, ContactModel::H}) {
    const double t_col = M_PI / std::sqrt(2e4 / (M_PI / 12));  // pair collision time, Model L
    const double coarse = energy_error<TypeParam>(model, t_col / 20, 0.3);
    const double fine = energy_error<TypeParam>(model, t_col / 40, 0.3);
    std::cout << "  energy error, model " << (model == ContactModel::L ? "L" : "H") << ": " << coarse
              << " at t_col/20, " << fine << " at t_col/40\n";
    EXPECT_LT(coarse, 2e-2);
    EXPECT_GT(coarse, 0.0);
    const double order = std::log2(coarse / fine);
    EXPECT_GT(order, 1.6) << "energy error should fall as dt^2 (model " << (model == ContactModel::L ? "L" : "H")
                          << ")";
    EXPECT_LT(order, 2.6);
  }
}

TYPED_TEST(Conservation, VelocityVerletIsTimeReversible) {
  Scene scene = plain_scene(2e4, 0.0, 0.0);
  scene.run.dt = 5e-4;
  const HostParticles start = gas(ContactModel::L, 9);
  Simulation<TypeParam> forward(scene, start);
  forward.run(1000);
  HostParticles turned = forward.to_host();
  for (auto& v : turned.v)
    for (double& c : v) c = -c;
  Simulation<TypeParam> back(scene, turned);
  back.run(1000);
  const HostParticles end = back.to_host();
  double worst = 0, moved = 0;
  for (size_t i = 0; i < end.size(); ++i) {
    const size_t k = static_cast<size_t>(end.gid[i] - 1);
    for (int d = 0; d < 3; ++d) {
      double dx = end.x[i][d] - start.x[k][d];
      dx -= 8.0 * std::round(dx / 8.0);
      worst = std::max(worst, std::abs(dx));
      worst = std::max(worst, std::abs(end.v[i][d] + start.v[k][d]));
      moved = std::max(moved, std::abs(turned.x[i][d] - start.x[k][d]));
    }
  }
  EXPECT_GT(moved, 0.1) << "the gas must actually move and collide";
  EXPECT_LT(worst, 1e-8) << "positions and (reversed) velocities must return to the start";
}

}  // namespace bagnold::test
