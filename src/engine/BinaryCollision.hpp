#pragma once
// A binary collision of two unit spheres measured step by step: contact time (interpolated
// where the overlap changes sign), restitution, final velocities, the deepest overlap and the
// kinetic energy before and after. Used by the collision tests, the hard cases and
// perf/accuracy_probe.
#include <algorithm>
#include <array>
#include <cmath>

#include "engine/Simulation.hpp"

namespace bagnold {

constexpr double kUnitSphereMass = M_PI / 6.0;  // unit diameter and density, like LAMMPS

struct CollisionResult {
  double contact_time = 0;  // interpolated between the steps where the overlap changes sign
  double restitution = 0;   // -v_n' / v_n
  std::array<double, 3> v_after{}, w_after{};
  double max_overlap = 0;                      // deepest overlap seen, in d
  double energy_before = 0, energy_after = 0;  // kinetic, translational and rotational
  bool touched = false;                        // the contact opened and closed again
  long steps = 0;                              // steps taken
};

// Sphere 1 (moving, at the origin side) approaches sphere 2 along x; sphere 2 is moving or frozen.
// x0 places the pair along a box box_x long (a long box tests precision far from the origin);
// sphere 1 may spin about z, the axis normal to the plane of the impact. Aimed, sphere 2 starts
// displaced along the relative velocity so that the first touch is exactly along x; otherwise
// it starts 0.002 d away along x.
template <class ExecSpace>
CollisionResult measure_collision(Scene scene, double vn, double vt, bool frozen_partner, double x0 = 10.0,
                                  double box_x = 40.0, double spin_z = 0.0, bool aimed = false) {
  HostParticles p;
  p.box.lo[0] = p.box.lo[1] = p.box.lo[2] = 0.0;
  p.box.hi[0] = box_x;
  p.box.hi[1] = p.box.hi[2] = 40.0;
  p.box.periodic[0] = p.box.periodic[1] = true;
  const double gap = 0.002;
  const double relative = frozen_partner ? 1.0 : 2.0;
  const double approach = aimed ? gap / (relative * vn) : 0.0;  // time to the first touch
  const double mass = kUnitSphereMass;
  p.add(1, 1, 0.5, mass, {x0, 20.0, 20.0});
  p.v.back() = {vn, vt, 0.0};
  p.omega.back() = {0.0, 0.0, spin_z};
  p.add(2, frozen_partner ? 2 : 1, 0.5, mass, {x0 + 1.0 + gap, 20.0 + (aimed ? relative * vt * approach : 0.0), 20.0});
  p.v.back() = {frozen_partner ? 0.0 : -vn, frozen_partner ? 0.0 : -vt, 0.0};
  if (frozen_partner) scene.particles.frozen_types = {2};
  scene.run.skin = 0.5;
  return on_precision(scene.run.precision, [&](auto precision) {
    Simulation<ExecSpace, decltype(precision)::value> sim(scene, p);
    auto overlap = [&]() {
      const HostParticles h = sim.to_host();
      const size_t a = h.gid[0] == 1 ? 0 : 1, b = 1 - a;
      double r2 = 0;
      for (int d = 0; d < 3; ++d) r2 += (h.x[a][d] - h.x[b][d]) * (h.x[a][d] - h.x[b][d]);
      return std::make_pair(1.0 - std::sqrt(r2), h);
    };
    CollisionResult out;
    out.energy_before = sim.thermo().ke_trans + sim.thermo().ke_rot;
    double t_start = -1, t_end = -1;
    double prev = overlap().first;
    const double v_rel = frozen_partner ? vn : 2 * vn;
    for (long k = 1; k < 2000000 && t_end < 0; ++k) {
      sim.step();
      out.steps = k;
      const auto [now, h] = overlap();
      if (prev <= 0 && now > 0) t_start = sim.time() - sim.dt() * now / (now - prev);
      if (prev > 0 && now <= 0) t_end = sim.time() - sim.dt() * now / (now - prev);
      prev = now;
      out.max_overlap = std::max(out.max_overlap, now);
    }
    out.touched = t_start > 0 && t_end > t_start;
    // a few steps more: the pair has separated, velocities are final
    sim.run(5);
    const HostParticles h = sim.to_host();
    const size_t a = h.gid[0] == 1 ? 0 : 1, b = 1 - a;
    out.contact_time = t_end - t_start;
    out.energy_after = sim.thermo().ke_trans + sim.thermo().ke_rot;
    out.restitution = -(h.v[a][0] - h.v[b][0]) / v_rel;
    out.v_after = h.v[a];
    out.w_after = h.omega[a];
    return out;
  });
}

}  // namespace bagnold
