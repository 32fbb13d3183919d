// One accuracy measurement and its cost, for perf/accuracy_cost. Prints one JSON object.
//
//   accuracy_probe collision [knobs]   Model L head-on pair at fixed restitution: the errors of the
//                                      restitution and of the contact time against the analytic
//                                      e and t_col (Silbert et al. 2001, Table 1 note)
//   accuracy_probe gas [knobs]         elastic frictionless gas (729 grains, phi = 0.22, fully
//                                      periodic) for 2 tau: relative drift of KE + elastic energy,
//                                      and the cost in atom-steps/s
// knobs: --steps-per-collision N --integrator verlet|gear --precision double|mixed|float
//        --kn K --restitution e --skin s --rebuild-every N --model L|H --time T
#include <Kokkos_Core.hpp>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>

#include "engine/BinaryCollision.hpp"

namespace {

using namespace bagnold;
using Space = Kokkos::DefaultExecutionSpace;

struct Knobs {
  double steps_per_collision = 50, kn = 2e5, restitution = 0.88, skin = 0.1, time = 2.0;
  long rebuild_every = 0;
  Integrator integrator = Integrator::Verlet;
  Precision precision = Precision::Double;
  ContactModel model = ContactModel::L;
};

Scene scene_of(const Knobs& k, bool elastic) {
  Scene s;
  s.path = "<accuracy_probe>";
  s.name = "probe";
  s.gravity = 0;
  s.contact.model = k.model;
  s.contact.kn = k.kn;
  s.contact.mu = 0;
  s.contact.gamma_n = 0;
  if (!elastic) s.contact.restitution = k.restitution;
  s.run.steps_per_collision = k.steps_per_collision;
  s.run.integrator = k.integrator;
  s.run.precision = k.precision;
  s.run.skin = k.skin;
  s.run.rebuild_every = k.rebuild_every;
  s.particles.max_initial_overlap = 0.5;
  return s;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void collision(const Knobs& k) {
  const Scene scene = scene_of(k, false);
  const auto t0 = std::chrono::steady_clock::now();
  const CollisionResult r = measure_collision<Space>(scene, 1.0, 0.0, false);
  const double wall = seconds_since(t0);
  Scene resolved = scene;
  const double m = kUnitSphereMass;
  resolved.resolve_for_grains(m);
  const double t_col = Scene::collision_time(resolved.contact.kn, resolved.contact.gamma_n, m);
  const double e = std::exp(-0.5 * resolved.contact.gamma_n * t_col);
  std::printf(
      "{\"restitution\": %.12g, \"restitution_error\": %.6g, \"contact_time_error\": %.6g, \"touched\": %s, "
      "\"steps\": %ld, \"seconds\": %.6g}\n",
      r.restitution, std::abs(r.restitution - e) / e, std::abs(r.contact_time / t_col - 1),
      r.touched ? "true" : "false", r.steps, wall);
}

// Elastic energy of every touching pair, minimum image in a fully periodic cube of side L.
double elastic_energy(const HostParticles& h, double L, double kn, ContactModel model) {
  double u = 0;
  for (size_t i = 0; i < h.size(); ++i)
    for (size_t j = i + 1; j < h.size(); ++j) {
      double r2 = 0;
      for (int d = 0; d < 3; ++d) {
        double dx = h.x[i][d] - h.x[j][d];
        dx -= L * std::round(dx / L);
        r2 += dx * dx;
      }
      const double overlap = h.radius[i] + h.radius[j] - std::sqrt(r2);
      if (overlap <= 0) continue;
      u += model == ContactModel::L ? 0.5 * kn * overlap * overlap : 0.4 * kn * std::pow(overlap, 2.5);  // d_eff = 1
    }
  return u;
}

void gas(const Knobs& k) {
  const Scene scene = scene_of(k, true);
  const double L = 12.0;
  const int per_side = 9;
  HostParticles p;
  for (int d = 0; d < 3; ++d) p.box.lo[d] = 0, p.box.hi[d] = L, p.box.periodic[d] = true;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> jitter(-0.1, 0.1);
  GlobalId id = 1;
  const double a = L / per_side;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j)
      for (int l = 0; l < per_side; ++l) {
        p.add(id++, 1, 0.5, kUnitSphereMass,
              {(i + 0.5) * a + jitter(rng), (j + 0.5) * a + jitter(rng), (l + 0.5) * a + jitter(rng)});
        p.v.back() = {normal(rng), normal(rng), normal(rng)};
      }
  on_precision(scene.run.precision, [&](auto precision) {
    Simulation<Space, decltype(precision)::value> sim(scene, p);
    auto energy = [&] {
      const ThermoRow row = sim.thermo();
      return row.ke_trans + row.ke_rot + elastic_energy(sim.to_host(), L, k.kn, k.model);
    };
    const double e0 = energy();
    const long steps = std::lround(k.time / sim.dt());
    const auto t0 = std::chrono::steady_clock::now();
    sim.run(steps);
    Space().fence();
    const double wall = seconds_since(t0);
    const double e1 = energy();
    std::printf(
        "{\"energy_drift\": %.6g, \"steps\": %ld, \"grains\": %d, \"seconds\": %.6g, \"atom_steps_per_second\": %.6g, "
        "\"neighbor_builds\": %d, \"dt\": %.6g}\n",
        std::abs(e1 - e0) / e0, steps, sim.n_owned(), wall, double(steps) * sim.n_owned() / wall, sim.neighbor_builds(),
        sim.dt());
  });
}

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  try {
    if (argc < 2) throw std::runtime_error("usage: accuracy_probe collision|gas [--knob value]...");
    const std::string mode = argv[1];
    Knobs k;
    for (int i = 2; i + 1 < argc; i += 2) {
      const std::string key = argv[i], value = argv[i + 1];
      if (key == "--steps-per-collision")
        k.steps_per_collision = std::stod(value);
      else if (key == "--kn")
        k.kn = std::stod(value);
      else if (key == "--restitution")
        k.restitution = std::stod(value);
      else if (key == "--skin")
        k.skin = std::stod(value);
      else if (key == "--time")
        k.time = std::stod(value);
      else if (key == "--rebuild-every")
        k.rebuild_every = std::stol(value);
      else if (key == "--integrator")
        k.integrator = value == "gear" ? Integrator::Gear : Integrator::Verlet;
      else if (key == "--precision")
        k.precision = value == "float" ? Precision::Float : value == "mixed" ? Precision::Mixed : Precision::Double;
      else if (key == "--model")
        k.model = value == "H" ? ContactModel::H : ContactModel::L;
      else
        throw std::runtime_error("unknown option " + key);
    }
    if (mode == "collision")
      collision(k);
    else if (mode == "gas")
      gas(k);
    else
      throw std::runtime_error("unknown mode " + mode);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "accuracy_probe: %s\n", e.what());
    return 2;
  }
  return 0;
}
