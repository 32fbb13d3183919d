#pragma once
// The starting state of a scene: read from its LAMMPS data file, or built (base + lattice pile).
// A random-packing base is made by bagnold itself: a gas of frictionless grains settles under
// gravity onto a disordered monolayer of frozen grains (backed by a square lattice), and a slice
// from well above that floor (past the layering it induces) becomes the base.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "scene/BuiltScene.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"

namespace bagnold {

// A rank's part of the starting state (all of it with one rank).
struct InitialState {
  HostParticles particles;
  StartingShare share = StartingShare::Whole;  // how `particles` relates to the whole
  CheckpointRows rows;                         // a restart's or warm start's rows, as `particles`
  bool built = false;
  BaseReport base;
  long pile_grains = 0;
};

namespace detail {

// Settle a random packing and cut the base slice out of it.
template <class ExecSpace>
HostParticles random_packing_base(const Scene& scene, SceneRandom& random, long& steps_taken, double& areal_fraction) {
  const double db = scene.base.diameter;
  const double floor_gap = 3.5 * db;  // slice starts this far above the floor: past its layering
  const double depth = floor_gap + scene.base.thickness + 3.0 * db;  // the loose top stays out too
  const bool three_d = scene.dimension == 3;
  const double area = three_d ? scene.pile.length * scene.pile.width : scene.pile.length;
  const double grain = three_d ? M_PI * db * db * db / 6 : M_PI * db * db / 4;
  const long count = static_cast<long>(std::ceil(depth * area * (three_d ? 0.64 : 0.84) / grain));

  Scene settle = scene;  // frictionless, strongly damped, upright: a dense random packing, quickly
  settle.contact.mu = 0;
  settle.contact.gamma_t_over_gamma_n = 0;
  settle.contact.model = ContactModel::L;
  // Softer springs allow a longer step; the overlaps (about depth x m g / kn) stay near 1e-3 d.
  settle.contact.kn = 5e3 * db * db;
  settle.contact.gamma_n = 0.5 * std::sqrt(8.0 * settle.contact.kn / (db * db * db));  // e_n about 0.16
  settle.theta_degrees = 0;
  settle.contact.restitution = std::nan("");  // the settling run's own damping and step, in double
  settle.run.steps_per_collision = 0;
  settle.run.integrator = Integrator::Verlet;
  settle.run.precision = Precision::Double;
  settle.run.rebuild_every = 0;
  settle.run.dt = Scene::collision_time(settle.contact.kn, settle.contact.gamma_n, db * db * db) / 25;
  settle.particles.max_initial_overlap = 0.05;
  // A disordered floor: an ordered one would template a crystal (a square lattice grows fcc).
  Scene floor_scene = scene;
  floor_scene.base.coverage = three_d ? 0.45 : 0.6;
  floor_scene.pile.diameter = db;
  HostParticles packing = lattice_base(floor_scene, BaseKind::DisorderedMonolayer, db, random);
  // Under it a square lattice of touching grains: soft, frictionless grains hitting the monolayer
  // could squeeze through its widest holes (just under d); none passes this one.
  const HostParticles under = lattice_base(floor_scene, BaseKind::Row, db, random);
  for (size_t i = 0; i < under.size(); ++i) {
    packing.add(static_cast<GlobalId>(packing.size()) + 1, 2, under.radius[i], under.mass[i],
                {under.x[i][0], under.x[i][1], -0.75 * db});
    packing.frozen.back() = 1;
  }
  add_gas(scene, 0.5 * db, count, db, random, packing);
  for (const auto& x : packing.x) packing.box.hi[2] = std::max(packing.box.hi[2], x[2] + db);

  Simulation<ExecSpace> sim(settle, packing);
  const long chunk = 2000;
  const double ke_settled = 1e-6 * db;  // per grain, in m g d: speeds of about 1e-3 sqrt(g d)
  steps_taken = 0;
  bool settled = false;
  while (steps_taken < scene.base.settle_steps) {
    sim.run(chunk);
    steps_taken += chunk;
    const ThermoRow t = sim.thermo();
    if ((t.ke_trans + t.ke_rot) / count < ke_settled && steps_taken > 20000) {
      settled = true;
      break;
    }
  }
  if (!settled) {  // a failure here is a scene problem (too few steps for its base), not a crash
    std::ostringstream why;
    why << "the random packing for the base had not settled after " << steps_taken << " steps (KE per grain above "
        << ke_settled << "); raise base.settle_steps";
    scene.fail("base.settle_steps", why.str());
  }
  const HostParticles packed = sim.to_host();
  const double z_from = 0.5 * db + floor_gap;
  areal_fraction = slab_areal_fraction(scene, packed, z_from, z_from + scene.base.thickness);
  return slice_as_base(packed, z_from, scene.base.thickness);
}

}  // namespace detail

// This rank's part of a new scene's starting state (collective). A data file: every rank reads
// it and keeps its share of the atoms. A built scene: the root makes the base (a random packing
// settles there first) and keeps it; every rank adds its share of the pile. The parts, in rank
// order, are the whole state in its order (share Part).
template <class ExecSpace>
InitialState build_initial_state(const Scene& scene, const Comm& comm = Comm::self()) {
  InitialState s;
  s.share = comm.size() > 1 ? StartingShare::Part : StartingShare::Whole;
  auto share = [&](long n, long& first) {
    first = n * comm.rank() / comm.size();
    return n * (comm.rank() + 1) / comm.size() - first;
  };
  if (!scene.built) {
    long first = 0;
    const long count = share(lammps_data_atom_count(scene.particles.lammps_data), first);
    s.particles = read_lammps_data(scene.particles.lammps_data, first, count);
    return s;
  }
  s.built = true;
  SceneRandom random(scene.particles.seed);
  HostParticles p;
  std::string error;
  long base_grains = 0;
  if (comm.is_root()) {
    try {
      const char* names[] = {"random_packing", "row", "disordered_monolayer", "flat_wall"};
      long settle_steps = 0;
      double areal_fraction = 0;
      if (scene.base.kind == BaseKind::RandomPacking)
        p = detail::random_packing_base<ExecSpace>(scene, random, settle_steps, areal_fraction);
      else
        p = lattice_base(scene, scene.base.kind, scene.base.diameter, random);
      s.base = describe_base(scene, p, names[static_cast<int>(scene.base.kind)]);
      if (scene.base.kind == BaseKind::FlatWall) s.base.top = 0.0;  // the wall's plane, z = 0
      s.base.settle_steps = settle_steps;
      if (scene.base.kind == BaseKind::RandomPacking) s.base.areal_fraction = areal_fraction;
      p.box = scene_box(scene, -scene.base.diameter, s.base.top + scene.pile.diameter);
      for (const auto& x : p.x) p.box.hi[2] = std::max(p.box.hi[2], x[2] + scene.pile.diameter);
      base_grains = static_cast<long>(p.size());
    } catch (const SceneError& e) {
      error = e.what();
    }
  }
  error = comm.first_message(error);
  if (!error.empty()) throw SceneError(error);
  if (comm.size() > 1) {  // the base's numbers, the box and the draws so far, from the root
    std::vector<char> bytes;
    std::string kind = s.base.kind, state = random.state();
    BaseNumbers numbers = BaseNumbers::of(s.base);
    append_bytes(bytes, &numbers, 1);
    append_bytes(bytes, &base_grains, 1);
    append_bytes(bytes, &p.box, 1);
    comm.broadcast(bytes);
    comm.broadcast(kind);
    comm.broadcast(state);
    if (!comm.is_root()) {
      const char* at = bytes.data();
      std::memcpy(&numbers, at, sizeof numbers);
      std::memcpy(&base_grains, at += sizeof numbers, sizeof base_grains);
      std::memcpy(&p.box, at += sizeof base_grains, sizeof p.box);
      s.base = numbers.report(kind);
      random.set_state(state);
    }
  }
  long first = 0;
  const long count = share(scene.pile.count(scene.dimension), first);
  add_lattice_pile(scene, s.base.top, random, p, static_cast<GlobalId>(base_grains) + 1, first, count);
  s.pile_grains = scene.pile.count(scene.dimension);
  s.particles = std::move(p);
  return s;
}

}  // namespace bagnold
