// Definitions of Simulation<ExecSpace>; included by one translation unit per execution space.
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <unordered_map>

#include "../kernels/Diagnostics.hpp"
#include "CheckpointViews.hpp"
#include "ForceDispatch.hpp"
#include "Simulation.hpp"

namespace bagnold {

namespace detail {
// A starting state made in code or read from a checkpoint must be finite as well (the data-file
// reader already refuses "nan" and "inf" with their line).
inline void check_finite_start(const Scene& scene, const HostParticles& initial) {
  for (size_t i = 0; i < initial.size(); ++i) {
    bool finite = std::isfinite(initial.radius[i]) && initial.radius[i] > 0 && std::isfinite(initial.mass[i]) && initial.mass[i] > 0;
    for (int d = 0; d < 3; ++d)
      finite = finite && std::isfinite(initial.x[i][d]) && std::isfinite(initial.v[i][d]) && std::isfinite(initial.omega[i][d]);
    if (!finite) {
      std::ostringstream why;
      why << "grain " << initial.gid[i];
      if (initial.source_line[i] > 0) why << " (" << scene.particles.lammps_data << ":" << initial.source_line[i] << ")";
      why << " starts with a position, velocity, spin, radius or mass that is not a finite positive number";
      scene.fail(scene.built ? "pile" : "particles.lammps_data", why.str());
    }
  }
}
}  // namespace detail

template <class ExecSpace>
Simulation<ExecSpace>::Simulation(const Scene& given, const HostParticles& initial, ExecSpace space) {
  SimulationState<ExecSpace>& s = state_;
  // ---- checks that need the particles
  const size_t n = initial.size();
  std::vector<std::uint8_t> frozen(n, 0);
  for (int t : given.particles.frozen_types) {
    bool any = false;
    for (size_t i = 0; i < n; ++i)
      if (initial.type[i] == t) frozen[i] = 1, any = true;
    if (!any && !given.built) given.fail("particles.frozen_types", "type " + std::to_string(t) + " matches no particle in " + given.particles.lammps_data);
  }
  double& m_min = lightest_moving_mass_;
  double r_max = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!frozen[i]) m_min = std::min(m_min, initial.mass[i]);
    r_max = std::max(r_max, initial.radius[i]);
    s.max_gid = std::max(s.max_gid, initial.gid[i]);
  }
  detail::check_finite_start(given, initial);
  Scene scene = given;
  scene.resolve_for_grains(m_min);

  s.space = space;
  s.box = initial.box;
  s.dt = scene.run.dt;
  s.skin = scene.run.skin;
  s.inertia_factor = scene.run.inertia_factor;
  s.flat_wall = scene.built && scene.base.kind == BaseKind::FlatWall;
  s.wall_z = 0.0;
  g_ = scene.gravity;
  gear_ = scene.run.integrator == Integrator::Gear;
  rebuild_every_ = scene.run.rebuild_every;
  overlap_warning_ = scene.run.overlap_warning;
  set_theta(scene.theta_degrees);

  const ContactSettings& c = scene.contact;
  if (std::isfinite(m_min)) {
    std::ostringstream why;
    if (2.0 * c.kn / m_min - 0.25 * c.gamma_n * c.gamma_n <= 0) {
      why << "gamma_n = " << c.gamma_n << " overdamps a contact of the lightest grains (m = " << m_min
          << "): needs gamma_n < sqrt(8 kn / m) = " << std::sqrt(8.0 * c.kn / m_min);
      scene.fail("contact.gamma_n", why.str());
    }
    // For Model H, sqrt(delta/d) <= 1 makes the linear collision time a lower bound. Above
    // t_col/10 velocity-Verlet's restitution error passes a few per cent for one pair, and a
    // grain with several contacts sees a higher frequency still (docs/accuracy-cost.md).
    t_col_ = Scene::collision_time(c.kn, c.gamma_n, m_min);
    if (s.dt > t_col_ / 10 * (1 + 1e-12)) {
      why << "dt = " << s.dt << " is above t_col/10 = " << t_col_ / 10 << " (t_col = " << t_col_
          << " for the lightest grains, m = " << m_min << "); the paper uses about t_col/50";
      scene.fail(scene.run.steps_per_collision > 0 ? "run.steps_per_collision" : "run.dt", why.str());
    }
  }
  s.ghost_cut = 2.0 * r_max + s.skin;
  for (int d = 0; d < 3; ++d)
    if (s.box.periodic[d] && s.box.length(d) <= 2.0 * s.ghost_cut) {
      std::ostringstream why;
      why << "the periodic box is " << s.box.length(d) << " d long in " << char('x' + d)
          << ", it must exceed twice the neighbor cutoff (2 x " << s.ghost_cut << ")";
      scene.fail(scene.built ? (d == 0 ? "pile.length" : "pile.width") : "particles.lammps_data", why.str());
    }

  // ---- device arrays from the host state
  Particles<memory_space>& p = s.particles;
  p.reserve(static_cast<int>(n));
  p.reserve_owned_only(static_cast<int>(n));
  p.n_owned = static_cast<int>(n);
  p.n_ghost = 0;
  {
    auto x = Kokkos::create_mirror_view(p.x);
    auto v = Kokkos::create_mirror_view(p.v);
    auto w = Kokkos::create_mirror_view(p.omega);
    auto radius = Kokkos::create_mirror_view(p.radius);
    auto mass = Kokkos::create_mirror_view(p.mass);
    auto type = Kokkos::create_mirror_view(p.type);
    auto gid = Kokkos::create_mirror_view(p.gid);
    auto fr = Kokkos::create_mirror_view(p.frozen);
    auto image = Kokkos::create_mirror_view(p.image);
    std::mt19937_64 rng(scene.particles.seed);
    std::uniform_real_distribution<double> jitter(-scene.particles.position_jitter, scene.particles.position_jitter);
    // the state starts as the precision's storage would hold it
    const Precision precision = scene.run.precision;
    auto as_position = [precision](double a) { return precision == Precision::Float ? double(float(a)) : a; };
    auto as_real = [precision](double a) { return precision == Precision::Double ? a : double(float(a)); };
    for (size_t i = 0; i < n; ++i) {
      for (int d = 0; d < 3; ++d) {
        x(i, d) = as_position(initial.x[i][d] + (frozen[i] || scene.particles.position_jitter == 0 ? 0.0 : jitter(rng)));
        v(i, d) = frozen[i] ? 0.0 : as_real(initial.v[i][d]);
        w(i, d) = frozen[i] ? 0.0 : as_real(initial.omega[i][d]);
        image(i, d) = initial.image[i][d];
      }
      radius(i) = initial.radius[i];
      mass(i) = initial.mass[i];
      type(i) = initial.type[i];
      gid(i) = initial.gid[i];
      fr(i) = frozen[i];
    }
    Kokkos::deep_copy(p.x, x);
    Kokkos::deep_copy(p.v, v);
    Kokkos::deep_copy(p.omega, w);
    Kokkos::deep_copy(p.radius, radius);
    Kokkos::deep_copy(p.mass, mass);
    Kokkos::deep_copy(p.type, type);
    Kokkos::deep_copy(p.gid, gid);
    Kokkos::deep_copy(p.frozen, fr);
    Kokkos::deep_copy(p.image, image);
  }
  if (gear_) p.reserve_gear_derivatives(static_cast<int>(n));
  kernels_ = select_kernels(scene, s);

  // ---- first neighbor list and forces; LAMMPS-like set-up: the history is not advanced
  // (the empty list saves no history, so every pair starts at u_t = 0)
  rebuild_ghosts();
  rebuild_neighbors();
  check_initial_overlaps(scene, initial);
  kernels_.forces(false, nullptr);
  if (gear_) kernels_.start();  // x'' and w' from these forces
  s.space.fence();
}

template <class ExecSpace>
void Simulation<ExecSpace>::step(const StressSink<memory_space>* stress) {
  if (gear_) {
    phase(Phase::Predict, kernels_.predict);   // x, v, a, a' (w, w', w'') by their Taylor series
  } else {
    phase(Phase::HalfKick, kernels_.half_kick);  // v += dt/2 F/m, w += dt/2 T/I
    phase(Phase::Drift, kernels_.drift);         // x += dt v
  }
  const bool rebuild = phase(Phase::Neighbors, [&] { return needs_rebuild(); });
  phase(Phase::Ghosts, [&] { rebuild ? rebuild_ghosts() : update_ghosts(); });
  phase(Phase::Neighbors, [&] { if (rebuild) rebuild_neighbors(); });
  phase(Phase::Forces, [&] { kernels_.forces(true, stress); });  // F, T and u_t at the new positions
  if (gear_) phase(Phase::Correct, kernels_.correct);            // every value by a'' - a''_predicted
  else phase(Phase::HalfKick, kernels_.half_kick);               // v += dt/2 F/m, w += dt/2 T/I
  ++step_;
  time_ += state_.dt;
}

// LAMMPS's check: some grain moved more than half the skin since the last build. The same
// reduction catches a position that is no longer finite, so the guard costs nothing extra.
// With rebuild_every = N the list is rebuilt every N steps and never checked (LAMMPS's
// "neigh_modify every N check no"): cheaper, and it misses contacts if N is too long.
template <class ExecSpace>
bool Simulation<ExecSpace>::needs_rebuild() const {
  const double half = 0.5 * state_.skin;
  const double moved2 = max_displacement_squared(state_.space, state_.particles);
  const double runaway = 1e3 * std::max({state_.box.length(0), state_.box.length(1), state_.box.length(2)});
  if (!(moved2 < runaway * runaway)) {
    const int bad = first_not_finite(state_.space, state_.particles);
    if (bad >= 0) report_not_finite(bad);
    std::ostringstream why;  // finite but absurd: wrapping it back into the box would take forever
    why << "step " << step_ + 1 << ": a grain moved " << std::sqrt(moved2) << " d since the last neighbor build, more than 1000 box lengths"
        << " (dt = " << state_.dt << "); its velocity is not physical";
    throw NumericalError(why.str());
  }
  if (rebuild_every_ > 0) return (step_ + 1) % rebuild_every_ == 0;
  return moved2 > half * half;
}

template <class ExecSpace>
void Simulation<ExecSpace>::report_not_finite(int index) const {
  const Particles<memory_space>& p = state_.particles;
  auto one = [&](const auto& view) {
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), Kokkos::subview(view, std::make_pair(index, index + 1), Kokkos::ALL));
    std::ostringstream o;
    o << "(" << h(0, 0) << ", " << h(0, 1) << ", " << h(0, 2) << ")";
    return o.str();
  };
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), Kokkos::subview(p.gid, std::make_pair(index, index + 1)));
  std::ostringstream why;
  why << "step " << step_ + 1 << " (t = " << time_ + state_.dt << "): grain " << gid(0)
      << " is no longer finite: x = " << one(p.x) << ", v = " << one(p.v) << ", w = " << one(p.omega)
      << ", F = " << one(p.force) << ", T = " << one(p.torque)
      << "; the time step is probably too large for the stiffness (dt = " << state_.dt << ", t_col = " << t_col_
      << "), or grains overlap too much";
  throw NumericalError(why.str());
}

// History keys are read before anything is renumbered; then owners wrap, are reordered by cell
// (memory locality for the contact loop) and the ghosts are remade.
template <class ExecSpace>
void Simulation<ExecSpace>::rebuild_ghosts() {
  SimulationState<ExecSpace>& s = state_;
  save_history(s.space, s.particles, s.list, s.max_gid, s.history);
  wrap_into_box(s.space, s.particles, s.box);
  sort_owned_by_cell(s.space, s.particles, s.box, s.ghost_cut, s.sort_scratch);
  build_periodic_ghosts(s.space, s.particles, s.box, s.ghost_cut, s.ghosts);
  update_ghosts();
}

template <class ExecSpace>
void Simulation<ExecSpace>::update_ghosts() {
  update_periodic_ghosts(state_.space, state_.particles, state_.box, state_.ghosts);
}

template <class ExecSpace>
void Simulation<ExecSpace>::rebuild_neighbors() {
  SimulationState<ExecSpace>& s = state_;
  kernels_.bin_and_build_list();
  restore_history(s.space, s.particles, s.list, s.history);
  Kokkos::deep_copy(s.space, s.particles.x_at_build,
                    Kokkos::subview(s.particles.x, std::make_pair(0, s.particles.n_owned), Kokkos::ALL));
}

template <class ExecSpace>
void Simulation<ExecSpace>::set_theta(double degrees) {
  // LAMMPS's fix gravity chute arithmetic, so both codes see the same bits.
  theta_degrees_ = degrees;
  const double deg2rad = M_PI / 180.0;
  const double polar = 180.0 - degrees;
  state_.gravity = Vec3{g_ * std::sin(deg2rad * polar), 0.0, g_ * std::cos(deg2rad * polar)};
}

template <class ExecSpace>
ThermoRow Simulation<ExecSpace>::thermo() const {
  const SimulationState<ExecSpace>& s = state_;
  const int bad = first_not_finite(s.space, s.particles);
  if (bad >= 0) report_not_finite(bad);
  const KineticEnergies ke = kinetic_energies(s.space, s.particles, s.inertia_factor);
  const MovingGrains moving = moving_grains(s.space, s.particles);
  const ContactCount contacts = count_contacts(s.space, s.particles, s.list);
  ThermoRow row{step_, time_, ke.translational, ke.rotational, contacts.pairs, theta_degrees_, moving.count, moving.mean_z};
  row.grain_contacts = contacts.per_grain_sum;
  if (s.flat_wall) {
    const long wall = wall_contacts(s.space, s.particles, s.wall_z);
    row.contacts += wall;
    row.grain_contacts += wall;
  }
  return row;
}

template <class ExecSpace>
double Simulation<ExecSpace>::max_overlap() const {
  return max_overlap_fraction(state_.space, state_.particles, state_.list);
}

template <class ExecSpace>
void Simulation<ExecSpace>::write_checkpoint(CheckpointWriter& w) const {
  const SimulationState<ExecSpace>& s = state_;
  const Particles<memory_space>& p = s.particles;
  s.space.fence();
  w.put_value("sim.step", step_);
  w.put_value("sim.time", time_);
  w.put_value("sim.theta", theta_degrees_);
  w.put_value("sim.n_owned", p.n_owned);
  w.put_value("sim.n_ghost", p.n_ghost);
  w.put_value("sim.max_gid", s.max_gid);
  const int n = p.n_local();
  put_view(w, "p.x", p.x, n);
  put_view(w, "p.v", p.v, n);
  put_view(w, "p.omega", p.omega, n);
  put_view(w, "p.force", p.force, n);
  put_view(w, "p.torque", p.torque, n);
  put_view(w, "p.radius", p.radius, n);
  put_view(w, "p.mass", p.mass, n);
  put_view(w, "p.type", p.type, n);
  put_view(w, "p.gid", p.gid, n);
  put_view(w, "p.frozen", p.frozen, n);
  put_view(w, "p.x_at_build", p.x_at_build, p.n_owned);
  put_view(w, "p.image", p.image, p.n_owned);
  put_view(w, "p.wall_shear", p.wall_shear, p.n_owned);
  if (gear_) {
    put_view(w, "p.acceleration", p.acceleration, p.n_owned);
    put_view(w, "p.jerk", p.jerk, p.n_owned);
    put_view(w, "p.spin_acceleration", p.spin_acceleration, p.n_owned);
    put_view(w, "p.spin_jerk", p.spin_jerk, p.n_owned);
  }
  const NeighborList<memory_space>& l = s.list;
  w.put_value("list.n_rows", l.n_rows);
  w.put_value("list.n_slots", l.n_slots);
  w.put_value("list.builds", l.builds);
  w.put_value("list.row_capacity", l.row_capacity);
  put_view(w, "list.offsets", l.offsets, l.n_rows + 1);
  put_view(w, "list.partners", l.partners, l.n_slots);
  put_view(w, "list.shear", l.shear, l.n_slots);
  w.put_value("ghosts.n_ghost", s.ghosts.n_ghost);
  put_view(w, "ghosts.source", s.ghosts.source, s.ghosts.n_ghost);
  put_view(w, "ghosts.shift", s.ghosts.shift, s.ghosts.n_ghost);
  put_view(w, "ghosts.first", s.ghosts.first, p.n_owned + 1);
}

template <class ExecSpace>
void Simulation<ExecSpace>::read_checkpoint(const CheckpointReader& r) {
  SimulationState<ExecSpace>& s = state_;
  Particles<memory_space>& p = s.particles;
  const int n_owned = r.get_value<int>("sim.n_owned");
  if (n_owned != p.n_owned)
    throw CheckpointError(r.path() + ": holds " + std::to_string(n_owned) + " grains, the scene " + std::to_string(p.n_owned));
  step_ = r.get_value<long>("sim.step");
  time_ = r.get_value<double>("sim.time");
  set_theta(r.get_value<double>("sim.theta"));
  p.n_ghost = r.get_value<int>("sim.n_ghost");
  s.max_gid = r.get_value<GlobalId>("sim.max_gid");
  const int n = p.n_local();
  p.reserve(n);
  get_view(r, "p.x", p.x);
  get_view(r, "p.v", p.v);
  get_view(r, "p.omega", p.omega);
  get_view(r, "p.force", p.force);
  get_view(r, "p.torque", p.torque);
  get_view(r, "p.radius", p.radius);
  get_view(r, "p.mass", p.mass);
  get_view(r, "p.type", p.type);
  get_view(r, "p.gid", p.gid);
  get_view(r, "p.frozen", p.frozen);
  get_view(r, "p.x_at_build", p.x_at_build);
  get_view(r, "p.image", p.image);
  get_view(r, "p.wall_shear", p.wall_shear);
  if (gear_) {
    get_view(r, "p.acceleration", p.acceleration);
    get_view(r, "p.jerk", p.jerk);
    get_view(r, "p.spin_acceleration", p.spin_acceleration);
    get_view(r, "p.spin_jerk", p.spin_jerk);
  }
  NeighborList<memory_space>& l = s.list;
  l.n_rows = r.get_value<int>("list.n_rows");
  l.n_slots = r.get_value<int>("list.n_slots");
  l.builds = r.get_value<int>("list.builds");
  l.row_capacity = r.get_value<int>("list.row_capacity");
  get_view(r, "list.offsets", l.offsets);
  get_view(r, "list.partners", l.partners);
  get_view(r, "list.shear", l.shear);
  s.ghosts.n_ghost = r.get_value<int>("ghosts.n_ghost");
  get_view(r, "ghosts.source", s.ghosts.source);
  get_view(r, "ghosts.shift", s.ghosts.shift);
  get_view(r, "ghosts.first", s.ghosts.first);
  s.space.fence();
}

template <class ExecSpace>
HostParticles Simulation<ExecSpace>::to_host() const {
  const Particles<memory_space>& p = state_.particles;
  HostParticles h;
  h.box = state_.box;
  const int n = p.n_owned;
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.x);
  auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.v);
  auto w = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.omega);
  auto radius = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.radius);
  auto mass = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.mass);
  auto type = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.type);
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
  auto frozen = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.frozen);
  auto image = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.image);
  for (int i = 0; i < n; ++i) {
    h.add(gid(i), type(i), radius(i), mass(i), {x(i, 0), x(i, 1), x(i, 2)});
    h.v.back() = {v(i, 0), v(i, 1), v(i, 2)};
    h.omega.back() = {w(i, 0), w(i, 1), w(i, 2)};
    h.image.back() = {image(i, 0), image(i, 1), image(i, 2)};
    h.frozen.back() = frozen(i);
  }
  return h;
}

template <class ExecSpace>
void Simulation<ExecSpace>::check_initial_overlaps(const Scene& scene, const HostParticles& initial) const {
  if (max_overlap() <= scene.particles.max_initial_overlap) return;
  // too deep: find the pair on the host to name it
  const SimulationState<ExecSpace>& s = state_;
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.particles.x);
  auto radius = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.particles.radius);
  auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.list.offsets);
  auto partners = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.list.partners);
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.particles.gid);
  const int n_owned = s.particles.n_owned;
  double worst = 0;
  GlobalId worst_a = 0, worst_b = 0;  // by global id: the owned order is not the file's order
  for (int i = 0; i < n_owned; ++i)
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      const int j = partners(k);
      double r2 = 0;
      for (int d = 0; d < 3; ++d) r2 += (x(i, d) - x(j, d)) * (x(i, d) - x(j, d));
      const double overlap = radius(i) + radius(j) - std::sqrt(r2);
      const double fraction = overlap / (2.0 * std::min(radius(i), radius(j)));
      if (fraction > worst) worst = fraction, worst_a = std::min(gid(i), gid(j)), worst_b = std::max(gid(i), gid(j));
    }
  if (worst > scene.particles.max_initial_overlap) {
    std::ostringstream why;
    auto where = [&](GlobalId id, bool first) {
      for (size_t k = 0; k < initial.size(); ++k)
        if (initial.gid[k] == id && initial.source_line[k] > 0)
          return first ? " (" + scene.particles.lammps_data + ":" + std::to_string(initial.source_line[k]) + ")"
                       : " (line " + std::to_string(initial.source_line[k]) + ")";
      return std::string();
    };
    why << "particles " << worst_a << where(worst_a, true) << " and " << worst_b << where(worst_b, false)
        << " overlap by " << worst
        << " of the smaller diameter, more than max_initial_overlap = " << scene.particles.max_initial_overlap;
    scene.fail("particles.max_initial_overlap", why.str());
  }
}

}  // namespace bagnold
