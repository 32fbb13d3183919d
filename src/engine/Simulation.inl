// Definitions of Simulation<ExecSpace, P>; included by one translation unit per execution space.
#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <unordered_map>

#include "kernels/Diagnostics.hpp"
#include "engine/CheckpointViews.hpp"
#include "engine/Decomposition.hpp"
#include "engine/ForceDispatch.hpp"
#include "engine/ParticleMessages.hpp"
#include "engine/Simulation.hpp"

namespace bagnold {

namespace detail {
// A starting state made in code or read from a checkpoint must be finite as well (the data-file
// reader already refuses "nan" and "inf" with their line).
inline void check_finite_start(const Scene& scene, const HostParticles& initial) {
  for (size_t i = 0; i < initial.size(); ++i) {
    bool finite = std::isfinite(initial.radius[i]) && initial.radius[i] > 0 && std::isfinite(initial.mass[i]) &&
                  initial.mass[i] > 0;
    for (int d = 0; d < 3; ++d)
      finite = finite && std::isfinite(initial.x[i][d]) && std::isfinite(initial.v[i][d]) &&
               std::isfinite(initial.omega[i][d]);
    if (!finite) {
      std::ostringstream why;
      why << "grain " << initial.gid[i];
      if (initial.source_line[i] > 0)
        why << " (" << scene.particles.lammps_data << ":" << initial.source_line[i] << ")";
      why << " starts with a position, velocity, spin, radius or mass that is not a finite positive number";
      scene.fail(scene.built ? "pile" : "particles.lammps_data", why.str());
    }
  }
}
}  // namespace detail

template <class ExecSpace, Precision P>
Simulation<ExecSpace, P>::Simulation(const Scene& given, const HostParticles& initial, ExecSpace space, Comm comm,
                                     StartingShare share)
    : comm_(comm) {
  if (given.run.precision != P)
    throw std::logic_error(std::string("Simulation<") + precision_name(P) + ">: the scene's run.precision is " +
                           precision_name(given.run.precision) + " (on_precision chooses the Simulation)");
  SimulationState<ExecSpace, P>& s = state_;
  const bool whole = share == StartingShare::Whole || comm_.size() == 1;
  // ---- checks that need the particles (with parts, every rank reports the first rank's finding)
  const size_t n = initial.size();
  const std::vector<std::uint8_t> frozen = frozen_flags(given, initial, whole);
  double& m_min = lightest_moving_mass_;
  double r_max = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!frozen[i]) m_min = std::min(m_min, initial.mass[i]);
    r_max = std::max(r_max, initial.radius[i]);
  }
  std::string problem;
  try {
    detail::check_finite_start(given, initial);
  } catch (const SceneError& e) {
    problem = e.what();
  }
  if (!whole) {
    problem = comm_.first_message(problem);
    m_min = -comm_.max(-m_min);
    r_max = comm_.max(r_max);
  }
  if (!problem.empty()) throw SceneError(problem);
  Scene scene = given;
  scene.resolve_for_grains(m_min);

  s.space = space;
  constexpr bool host_backend = Kokkos::SpaceAccessibility<Kokkos::HostSpace, memory_space>::accessible;
  if (scene.run.neighbor_list == NeighborListKind::Half && !host_backend)
    scene.fail("run.neighbor_list",
               "a half list needs a host backend (Serial or OpenMP); use \"full\" or \"auto\" on this one");
  s.list.half = scene.run.neighbor_list == NeighborListKind::Half ||
                (scene.run.neighbor_list == NeighborListKind::Auto && host_backend);
  s.box = initial.box;
  s.dt = scene.run.dt;
  s.skin = scene.run.skin;
  s.inertia_factor = scene.run.inertia_factor;
  s.flat_wall = scene.built && scene.base.kind == BaseKind::FlatWall;
  s.wall_z = 0.0;
  g_ = scene.gravity;
  gear_ = scene.run.integrator == Integrator::Gear;
  rebuild_every_ = scene.run.rebuild_every;
  skin_check_ = scene.run.skin_check;
  overlap_warning_ = scene.run.overlap_warning;
  budget_on_ = scene.run.energy_budget;
  set_theta(scene.theta_degrees);

  check_time_step(scene, m_min);
  s.ghost_cut = 2.0 * r_max + s.skin;
  check_box_against_cutoff(scene);
  const std::array<int, 2> ranks = choose_decomposition(scene, s.box, comm_.size(), s.ghost_cut);
  const DomainGrid grid = DomainGrid::of(s.box, ranks[0], ranks[1], comm_.rank());
  s.halo.set_grid(grid, comm_);
  total_grains_ = whole ? static_cast<long>(n) : comm_.sum(static_cast<long>(n));

  const int n_mine = upload_owned_grains(scene, initial, frozen, grid, whole ? StartingShare::Whole : share);
  Particles<memory_space, P>& p = s.particles;
  if (gear_) p.reserve_gear_derivatives(n_mine);
  kernels_ = select_kernels(scene, s);

  // ---- first neighbor list and forces; LAMMPS-like set-up: the history is not advanced
  // (the empty list saves no history, so every pair starts at u_t = 0)
  rebuild_ghosts();
  rebuild_neighbors(step_);
  check_initial_overlaps(scene, initial);
  kernels_.forces(false, nullptr);
  if (gear_) kernels_.start();  // x'' and w' from these forces
  s.space.fence();
}

// Which grains are frozen (the scene's frozen types); a type that matches no grain of a data file is a mistake.
template <class ExecSpace, Precision P>
std::vector<std::uint8_t> Simulation<ExecSpace, P>::frozen_flags(const Scene& given, const HostParticles& initial,
                                                                 bool whole) const {
  const size_t n = initial.size();
  std::vector<std::uint8_t> frozen(n, 0);
  for (int t : given.particles.frozen_types) {
    bool any = false;
    for (size_t i = 0; i < n; ++i)
      if (initial.type[i] == t) frozen[i] = 1, any = true;
    if (!whole) any = comm_.any(any);
    if (!any && !given.built)
      given.fail("particles.frozen_types",
                 "type " + std::to_string(t) + " matches no particle in " + given.particles.lammps_data);
  }
  return frozen;
}

// The contact must not be overdamped, and dt must resolve it (at most t_col/10).
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::check_time_step(const Scene& scene, double m_min) {
  const SimulationState<ExecSpace, P>& s = state_;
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
}

// Each periodic length must exceed twice the neighbor cutoff, so that no grain meets its own image.
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::check_box_against_cutoff(const Scene& scene) const {
  const SimulationState<ExecSpace, P>& s = state_;
  for (int d = 0; d < 3; ++d)
    if (s.box.periodic[d] && s.box.length(d) <= 2.0 * s.ghost_cut) {
      std::ostringstream why;
      why << "the periodic box is " << s.box.length(d) << " d long in " << char('x' + d)
          << ", it must exceed twice the neighbor cutoff (2 x " << s.ghost_cut << ")";
      scene.fail(scene.built ? (d == 0 ? "pile.length" : "pile.width") : "particles.lammps_data", why.str());
    }
}

// This rank's grains onto the device, as the precision's storage would hold them; returns their count.
template <class ExecSpace, Precision P>
int Simulation<ExecSpace, P>::upload_owned_grains(const Scene& scene, const HostParticles& given,
                                                  const std::vector<std::uint8_t>& given_frozen, const DomainGrid& grid,
                                                  StartingShare share) {
  SimulationState<ExecSpace, P>& s = state_;
  const bool whole = share == StartingShare::Whole;
  // the starting state as the precision's storage would hold it; the jitter draws for every
  // grain in file order (three per moving grain), so all ranks agree on every position: a part
  // skips the draws of the parts before it
  std::mt19937_64 rng(scene.particles.seed);
  std::uniform_real_distribution<double> jitter(-scene.particles.position_jitter, scene.particles.position_jitter);
  const bool jittered = scene.particles.position_jitter != 0;
  if (!whole) {
    long moving = 0;
    for (std::uint8_t f : given_frozen) moving += f ? 0 : 1;
    const long moving_below = comm_.sum_below(moving);
    if (jittered) rng.discard(3 * static_cast<unsigned long long>(moving_below));
  }
  // (the positions as stored: each grain's rank is chosen from the value it will have)
  auto as_position = [](double a) { return double(typename PrecisionTraits<P>::Position(a)); };
  std::vector<std::array<double, 3>> given_start(given.size());
  for (size_t i = 0; i < given.size(); ++i)
    for (int d = 0; d < 3; ++d)
      given_start[i][d] = as_position(given.x[i][d] + (given_frozen[i] || !jittered ? 0.0 : jitter(rng)));
  auto owner_of = [&](const std::array<double, 3>& x) {
    return grid.owner(wrapped(s.box, 0, x[0]), wrapped(s.box, 1, x[1]));
  };
  // with parts, each grain goes to the rank of its block, and a rank's grains are put in the
  // order the whole would have them in
  HostParticles arrived;
  std::vector<std::array<double, 3>> arrived_start;
  std::vector<std::uint8_t> arrived_frozen;
  if (!whole) {
    parted_ = true;
    const long first_index = comm_.sum_below(static_cast<long>(given.size()));
    std::vector<HostParticles> out(comm_.size());
    start_rank_.resize(given.size());
    for (size_t i = 0; i < given.size(); ++i) {
      const int r = start_rank_[i] = owner_of(given_start[i]);
      const GlobalId key = share == StartingShare::PartByGid ? given.gid[i] : first_index + static_cast<long>(i);
      HostParticles& o = out[r];
      o.add(given.gid[i], given.type[i], given.radius[i], given.mass[i], given_start[i]);
      o.v.back() = given.v[i], o.omega.back() = given.omega[i], o.image.back() = given.image[i];
      o.frozen.back() = given_frozen[i];
      o.source_line.back() = key;  // (the sort key travels in source_line)
    }
    std::vector<std::vector<char>> bytes(comm_.size());
    for (int r = 0; r < comm_.size(); ++r) bytes[r] = to_bytes(out[r]), out[r] = HostParticles();
    HostParticles unsorted;
    for (const std::vector<char>& b : comm_.all_to_all(bytes)) append_from_bytes(unsorted, b);
    std::vector<size_t> order(unsorted.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t b) { return unsorted.source_line[a] < unsorted.source_line[b]; });
    for (size_t k : order) {
      arrived.add(unsorted.gid[k], unsorted.type[k], unsorted.radius[k], unsorted.mass[k], unsorted.x[k]);
      arrived.v.back() = unsorted.v[k], arrived.omega.back() = unsorted.omega[k],
      arrived.image.back() = unsorted.image[k];
      arrived_start.push_back(unsorted.x[k]);
      arrived_frozen.push_back(unsorted.frozen[k]);
    }
  }
  const HostParticles& initial = whole ? given : arrived;
  const std::vector<std::array<double, 3>>& start = whole ? given_start : arrived_start;
  const std::vector<std::uint8_t>& frozen = whole ? given_frozen : arrived_frozen;
  std::vector<size_t> mine;
  for (size_t i = 0; i < initial.size(); ++i)
    if (!whole || owner_of(start[i]) == comm_.rank()) mine.push_back(i);
  const int n_mine = static_cast<int>(mine.size());
  Particles<memory_space, P>& p = s.particles;
  p.flat_wall = s.flat_wall;
  p.reserve(n_mine);
  p.reserve_owned_only(n_mine);
  p.n_owned = n_mine;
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
    for (int k = 0; k < n_mine; ++k) {
      const size_t i = mine[k];
      for (int d = 0; d < 3; ++d) {
        x(k, d) = start[i][d];
        v(k, d) = frozen[i] ? 0.0 : initial.v[i][d];
        w(k, d) = frozen[i] ? 0.0 : initial.omega[i][d];
        image(k, d) = initial.image[i][d];
      }
      radius(k) = initial.radius[i];
      mass(k) = initial.mass[i];
      type(k) = initial.type[i];
      gid(k) = initial.gid[i];
      fr(k) = frozen[i];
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
  return n_mine;
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::step(const ContactSink<memory_space>* stress, bool leave_kick) {
  double moved2 = -1;  // the drift's skin check; Gear's prediction leaves it to needs_rebuild
  state_.skin_shift = frame_.shift((step_ + 1 - built_at_step_) * state_.dt);  // the mean flow's part of a displacement
  if (gear_) {
    phase(Phase::Predict, kernels_.predict);  // x, v, a, a' (w, w', w'') by their Taylor series
  } else if (kick_left_) {
    moved2 = phase(Phase::KickKickDrift, kernels_.kick_kick_drift);  // the last step's half-kick, then the two below
    kick_left_ = false;
  } else {
    phase(Phase::HalfKick, kernels_.half_kick);    // v += dt/2 F/m, w += dt/2 T/I
    moved2 = phase(Phase::Drift, kernels_.drift);  // x += dt v, and how far since the last build
  }
  const bool rebuild = phase(Phase::Neighbors, [&] { return needs_rebuild(moved2); });
  phase(Phase::Ghosts, [&] { rebuild ? rebuild_ghosts() : update_ghosts(); });
  phase(Phase::Neighbors, [&] {
    if (rebuild) rebuild_neighbors(step_ + 1);
  });
  ContactSink<memory_space> with_budget;
  const ContactSink<memory_space>* sink = sink_for_step(stress, with_budget);
  phase(Phase::Forces, [&] { kernels_.forces(true, sink); });             // F, T and u_t at the new positions
  if (budget_on_) phase(Phase::Sampling, [&] { add_step_to_budget(); });  // this step's energy terms
  if (gear_)
    phase(Phase::Correct, kernels_.correct);  // every value by a'' - a''_predicted
  else if (leave_kick)
    kick_left_ = true;  // done with the next step's drift
  else
    phase(Phase::HalfKick, kernels_.half_kick);  // v += dt/2 F/m, w += dt/2 T/I
  ++step_;
  time_ += state_.dt;
}

// The force phase's sink: the sampler's (stress) on its steps, with the budget's booking on every
// step of a scene that asks for it.
template <class ExecSpace, Precision P>
const ContactSink<typename ExecSpace::memory_space>* Simulation<ExecSpace, P>::sink_for_step(
    const ContactSink<memory_space>* stress, ContactSink<memory_space>& with_budget) {
  if (!budget_on_) return stress;
  const Particles<memory_space, P>& p = state_.particles;
  BudgetTerms<memory_space>& work = state_.budget_work;
  if (work.extent(0) < static_cast<size_t>(p.n_owned))
    work = BudgetTerms<memory_space>("Budget::work", p.x.extent(0));
  else
    Kokkos::deep_copy(state_.space, work, 0.0);  // (the last step's terms, kept for the profiles until now)
  if (!ledger_.started) {                        // the kinetic energy the account starts from
    const KineticEnergies ke = kinetic_energies(state_.space, p, state_.inertia_factor);
    ledger_.kinetic_start = ke.translational + ke.rotational;
  }
  if (stress) with_budget = *stress;
  with_budget.stress = stress != nullptr;
  with_budget.budget = true;
  with_budget.work = work;
  return &with_budget;
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::add_step_to_budget() {
  double step[budget::Count] = {};
  budget_step_sums(state_.space, state_.particles, state_.budget_work, state_.gravity, state_.dt, step);
  ledger_.add_step(step);
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::finish_kick() {
  if (!kick_left_) return;
  phase(Phase::HalfKick, kernels_.half_kick);
  kick_left_ = false;
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::require_finished_kick(const char* reader) const {
  if (kick_left_)
    throw std::logic_error(
        std::string("Simulation::") + reader +
        ": the last step left its closing half-kick (velocities lag half a step); call finish_kick first");
}

// LAMMPS's check: some grain moved more than half the skin since the last build. In the frame of
// a mean flow (kernels/SkinFrame.hpp) the displacements are measured from where the flow carries
// each grain, and the shear takes its part of the skin. The same reduction catches a position that
// is no longer finite, so the guard costs nothing extra. The maximum is over all ranks, so every
// rank rebuilds at the same step as one rank would.
// With rebuild_every = N the list is rebuilt every N steps and never checked (LAMMPS's
// "neigh_modify every N check no"): cheaper, and it misses contacts if N is too long.
template <class ExecSpace, Precision P>
bool Simulation<ExecSpace, P>::needs_rebuild(double local_moved2) const {
  const double half = 0.5 * state_.skin;
  const double moved2 = comm_.max(
      local_moved2 >= 0 ? local_moved2 : max_displacement_squared(state_.space, state_.particles, state_.skin_shift));
  const double runaway = 1e3 * std::max({state_.box.length(0), state_.box.length(1), state_.box.length(2)});
  if (!(moved2 < runaway * runaway)) {
    stop_if_not_finite();
    std::ostringstream why;  // finite but absurd: wrapping it back into the box would take forever
    why << "step " << step_ + 1 << ": a grain moved " << std::sqrt(moved2)
        << " d since the last neighbor build (less the mean flow's part), more than 1000 box lengths"
        << " (dt = " << state_.dt << "); its velocity is not physical";
    throw NumericalError(why.str());
  }
  if (rebuild_every_ > 0) return (step_ + 1) % rebuild_every_ == 0;
  if (!frame_.in_use) return moved2 > half * half;
  const double t = (step_ + 1 - built_at_step_) * state_.dt;                        // since the build
  const double peculiar = std::max(std::sqrt(moved2), t * frame_.frozen_speed);     // (a frozen grain's: it stays put)
  const double skin_left = state_.skin - t * frame_.shear_rate * state_.ghost_cut;  // the skin less the shear's part
  return 2.0 * peculiar > skin_left || peculiar + t * frame_.top_speed > state_.ghost_cut;
}

// The skin check's frame for the list just built (kernels/SkinFrame.hpp): the least-squares line
// of the grains' velocities against height, from exact fixed-point sums over every rank, taken
// where it predicts a longer interval to the next build than LAMMPS's check.
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::choose_skin_frame() {
  frame_ = SkinFrame{};
  if (skin_check_ != SkinCheck::MeanFlow || rebuild_every_ > 0) return;
  const SimulationState<ExecSpace, P>& s = state_;
  std::array<double, 2> range = flow_fit_ranges(s.space, s.particles);
  comm_.max_in_place(range.data(), range.size());
  if (!(range[0] > 0 && range[0] < 1e300 && range[1] > 0 && range[1] < 1e300)) return;  // at rest, or not finite
  const double z_unit = range[0] / kFitScale, v_unit = range[1] / kFitScale;
  FlowFitSums sums = flow_fit_sums(s.space, s.particles, z_unit, v_unit);
  comm_.sum_in_place(&sums.n, sizeof(FlowFitSums) / sizeof(long));
  const SkinFrame line = fit_mean_flow(sums, z_unit, v_unit, s.box.periodic[2]);
  if (!line.in_use) return;
  FlowSpread spread = flow_spread(s.space, s.particles, line.at_zero, line.shear);
  comm_.max_in_place(&spread.deviation2, sizeof(FlowSpread) / sizeof(double));
  frame_ = choose_frame(line, spread, s.ghost_cut);
}

template <class ExecSpace, Precision P>
std::string Simulation<ExecSpace, P>::not_finite_message(int index) const {
  const Particles<memory_space, P>& p = state_.particles;
  // Whole views: this is the failure path, and on a GPU a one-row slice of a LayoutLeft view is
  // not contiguous, which deep_copy cannot move between host and device.
  auto one = [&](const auto& view) {
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
    std::ostringstream o;
    o << "(" << h(index, 0) << ", " << h(index, 1) << ", " << h(index, 2) << ")";
    return o.str();
  };
  auto all_gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
  auto gid = Kokkos::subview(all_gid, std::make_pair(index, index + 1));
  std::ostringstream why;
  why << "step " << step_ + 1 << " (t = " << time_ + state_.dt << "): grain " << gid(0)
      << " is no longer finite: x = " << one(p.x) << ", v = " << one(p.v) << ", w = " << one(p.omega)
      << ", F = " << one(p.force) << ", T = " << one(p.torque)
      << "; the time step is probably too large for the stiffness (dt = " << state_.dt << ", t_col = " << t_col_
      << "), or grains overlap too much";
  return why.str();
}

// The rank that holds a non-finite grain names it; every rank throws the same error.
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::stop_if_not_finite() const {
  const int bad = first_not_finite(state_.space, state_.particles);
  const std::string why = comm_.first_message(bad >= 0 ? not_finite_message(bad) : std::string());
  if (!why.empty()) throw NumericalError(why);
}

// History keys are read before anything moves; then owners wrap, go to the rank whose block
// holds them (history rows with them), are reordered by cell (memory locality for the contact
// loop) and the ghosts are remade.
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::rebuild_ghosts() {
  SimulationState<ExecSpace, P>& s = state_;
  save_history(s.space, s.particles, s.list, s.history);
  // the old slots are done with: freed before the rebuild's scratch is allocated (peak memory)
  s.list.partners = Kokkos::View<int*, memory_space>();
  s.list.shear = typename NeighborList<memory_space, P>::ShearView();
  s.list.touching = Kokkos::View<Touching*, memory_space>();
  wrap_into_box(s.space, s.particles, s.box);
  s.halo.migrate(s.space, s.particles, s.history);
  sort_owned_by_cell(s.space, s.particles, s.halo.grid().block_box(), s.ghost_cut, s.sort_scratch);
  s.halo.build(s.space, s.particles, s.ghost_cut);
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::update_ghosts() {
  state_.halo.update(state_.space, state_.particles);
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::rebuild_neighbors(const long positions_step) {
  SimulationState<ExecSpace, P>& s = state_;
  kernels_.bin_and_build_list();
  s.list.slab_start = s.sort_scratch.slab_start;  // the slabs of the order the list was built in
  s.list.n_slabs = s.sort_scratch.n_slabs;
  restore_history(s.space, s.particles, s.list, s.history);
  s.history = HistorySnapshot<memory_space, P>();             // taken again at the next rebuild
  const auto owned = std::make_pair(0, s.particles.n_owned);  // the owned count changes as grains change rank
  Kokkos::deep_copy(s.space, Kokkos::subview(s.particles.x_at_build, owned, Kokkos::ALL),
                    Kokkos::subview(s.particles.x, owned, Kokkos::ALL));
  built_at_step_ = positions_step;
  choose_skin_frame();
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::set_theta(double degrees) {
  // LAMMPS's fix gravity chute arithmetic, so both codes see the same bits.
  theta_degrees_ = degrees;
  const double deg2rad = M_PI / 180.0;
  const double polar = 180.0 - degrees;
  state_.gravity = Vec3{g_ * std::sin(deg2rad * polar), 0.0, g_ * std::cos(deg2rad * polar)};
}

template <class ExecSpace, Precision P>
ThermoRow Simulation<ExecSpace, P>::thermo() const {
  require_finished_kick("thermo");
  const SimulationState<ExecSpace, P>& s = state_;
  stop_if_not_finite();
  const KineticEnergies ke = kinetic_energies(s.space, s.particles, s.inertia_factor);
  const MovingGrains moving = moving_grains(s.space, s.particles);
  const ContactCount contacts = count_contacts(s.space, s.particles, s.list);
  const long wall = s.flat_wall ? wall_contacts(s.space, s.particles, s.wall_z) : 0;
  double real[3] = {ke.translational, ke.rotational, moving.sum_z};
  long integer[4] = {moving.count, contacts.twice, contacts.per_grain_sum, wall};
  comm_.sum_in_place(real, 3);
  comm_.sum_in_place(integer, 4);
  ThermoRow row{step_,
                time_,
                real[0],
                real[1],
                integer[1] / 2 + integer[3],
                theta_degrees_,
                integer[0],
                integer[0] > 0 ? real[2] / integer[0] : 0.0};
  row.grain_contacts = integer[2] + integer[3];
  if (budget_on_) {
    std::vector<double> sums = ledger_.values();
    comm_.sum_in_place(sums.data(), sums.size());
    EnergyLedger all = EnergyLedger::from(sums);
    all.started = ledger_.started;
    row.has_budget = true;
    row.budget = all.started ? BudgetRow::of(all, real[0] + real[1]) : BudgetRow{};
  }
  return row;
}

template <class ExecSpace, Precision P>
double Simulation<ExecSpace, P>::max_overlap() const {
  return comm_.max(max_overlap_fraction(state_.space, state_.particles, state_.list));
}

namespace detail {
// Host copies of a view's first `rows` rows, flattened row-major, as doubles.
template <class View>
std::vector<double> rows_as_doubles(const View& view, int rows) {
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), view);
  const int width = View::rank == 1 ? 1 : static_cast<int>(h.extent(1));
  std::vector<double> out(static_cast<size_t>(rows) * width);
  for (int i = 0; i < rows; ++i)
    for (int c = 0; c < width; ++c) out[static_cast<size_t>(i) * width + c] = static_cast<double>(entry(h, i, c));
  return out;
}

}  // namespace detail

// Each rank puts its own grains' rows, one record per field ("grain.x", "grain.v", ...), their
// gids ("grain.gid_order") and their history; the file holds the ranks' rows in rank order.
template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::write_checkpoint(CheckpointWriter& w) const {
  require_finished_kick("write_checkpoint");
  const SimulationState<ExecSpace, P>& s = state_;
  Particles<memory_space, P> p = s.particles;  // shallow: the field visitor is not const
  s.space.fence();
  const int n = p.n_owned;
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
  // the history in full orientation (both grains' rows), as a rebuild keeps it: any list kind and
  // any rank count can restart from it
  HistorySnapshot<memory_space, P> snap;
  save_history(s.space, s.particles, s.list, snap);
  auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap.offsets);
  auto partner_gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap.partner_gid);
  auto shear = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), snap.shear);
  std::vector<int> lengths(n);
  std::vector<double> history;
  for (int i = 0; i < n; ++i) {
    lengths[i] = offsets(i + 1) - offsets(i);
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      history.push_back(static_cast<double>(partner_gid(k)));
      for (int d = 0; d < 3; ++d) history.push_back(shear(k, d));
    }
  }
  std::vector<double> ledger = ledger_.values();  // (every rank's account, summed)
  comm_.sum_in_place(ledger.data(), ledger.size());
  const long grains = comm_.sum(static_cast<long>(n));
  w.put_value("sim.step", step_);
  w.put_value("sim.time", time_);
  w.put_value("sim.theta", theta_degrees_);
  w.put_value("sim.box", s.box);
  w.put_value("sim.grains", grains);
  w.put_value("sim.ranks", comm_.size());
  w.put_string("sim.precision", precision_name(P));
  w.put_value("list.builds", s.list.builds);
  if (budget_on_) {
    ledger.back() = ledger_.started ? 1.0 : 0.0;
    w.put("budget.ledger", ledger);
  }
  const SkinFrame& f = frame_;
  w.put("list.skin_frame",
        std::vector<double>{double(built_at_step_), double(f.in_use), f.at_zero.x, f.at_zero.y, f.at_zero.z, f.shear.x,
                            f.shear.y, f.shear.z, f.shear_rate, f.frozen_speed, f.top_speed});
  w.put_rows("grain.gid_order", std::vector<GlobalId>(gid.data(), gid.data() + n));
  p.for_each_owned_field([&](const char* name, auto& view) {
    w.put_rows(std::string("grain.") + name, detail::rows_as_doubles(view, n));
  });
  w.put_rows("grain.x_at_build", detail::rows_as_doubles(p.x_at_build, n));
  w.put_rows("history.lengths", lengths);
  w.put_rows("history.entries", history);
}

// The grains as they were at the last neighbor build (x = x_at_build): the Simulation made from
// them builds the same list that run had; read_checkpoint() then puts back the present state.
template <class ExecSpace, Precision P>
HostParticles Simulation<ExecSpace, P>::particles_in_checkpoint(const CheckpointReader& r) {
  return CheckpointRows::whole(r).particles(r.get_value<Box>("sim.box"), r.path());
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::adopt_msd_reference_by_gid(const CheckpointReader& r) {
  const auto yz = r.get<double>("msd.yz");
  const auto bulk = r.get<std::uint8_t>("msd.bulk");
  Particles<memory_space, P>& p = state_.particles;
  p.tracks_msd = true;
  p.reserve_owned_only(p.n_owned);
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
  auto ref = Kokkos::create_mirror_view(p.msd_reference);
  for (int i = 0; i < p.n_owned; ++i) {
    const auto g = static_cast<size_t>(gid(i));
    if (2 * g + 1 >= yz.size() || g >= bulk.size())
      throw CheckpointError(r.path() + ": records 'msd.yz' and 'msd.bulk' do not reach grain " + std::to_string(g));
    ref(i, 0) = yz[2 * g], ref(i, 1) = yz[2 * g + 1], ref(i, 2) = bulk[g] ? 1.0 : 0.0;
  }
  Kokkos::deep_copy(p.msd_reference, ref);
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::read_checkpoint(const CheckpointReader& r, bool warm) {
  read_checkpoint(r, CheckpointRows::whole(r), warm);
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::read_checkpoint(const CheckpointReader& r, const CheckpointRows& given, bool warm) {
  SimulationState<ExecSpace, P>& s = state_;
  Particles<memory_space, P>& p = s.particles;
  const long grains = r.get_value<long>("sim.grains");
  if (grains != total_grains_)
    throw CheckpointError(r.path() + ": holds " + std::to_string(grains) + " grains, the scene " +
                          std::to_string(total_grains_));
  const long their_step = r.get_value<long>("sim.step");
  // a restart goes on in the precision it ran in (a checkpoint without the record is double's); a
  // warm start is a new run and may take another
  const std::string their_precision = r.has("sim.precision") ? r.get_string("sim.precision") : "double";
  if (!warm && their_precision != precision_name(P))
    throw CheckpointError(r.path() + ": written by a run in " + their_precision + " precision, and run.precision is " +
                          precision_name(P) + "; a restart continues in the precision it started in");
  if (!warm) {  // a warm start keeps its own clock (step 0, t = 0) and its scene's angle
    step_ = their_step;
    time_ = r.get_value<double>("sim.time");
    set_theta(r.get_value<double>("sim.theta"));
    s.list.builds = r.get_value<int>("list.builds");
    // the budget's account goes on (the root holds the sum; a warm start opens a new one)
    if (budget_on_ && r.has("budget.ledger")) {
      ledger_ = EnergyLedger::from(r.get<double>("budget.ledger"));
      if (!comm_.is_root()) {
        const bool started = ledger_.started;
        ledger_ = EnergyLedger{};
        ledger_.started = started;
      }
    }
  }
  // the frame the list had (the rebuild from the build positions fitted one to the present velocities)
  frame_ = SkinFrame{};
  built_at_step_ = step_;  // (a checkpoint without a frame had LAMMPS's check, which needs no step)
  if (r.has("list.skin_frame")) {
    const auto f = r.get<double>("list.skin_frame");
    bool finite = f.size() == 11;
    for (double value : f) finite = finite && std::isfinite(value);
    if (!finite)
      throw CheckpointError(r.path() + ": record 'list.skin_frame' has the wrong size or a value that is not finite");
    built_at_step_ = static_cast<long>(f[0]) - their_step + step_;
    frame_.in_use = f[1] != 0;
    frame_.at_zero = {f[2], f[3], f[4]};
    frame_.shear = {f[5], f[6], f[7]};
    frame_.shear_rate = f[8];
    frame_.frozen_speed = f[9];
    frame_.top_speed = f[10];
  }
  // the rows of this rank's grains: sent here by the ranks whose part held them, as the grains were
  if (parted_ && start_rank_.size() != given.size())
    throw std::logic_error("read_checkpoint: not the rows this Simulation was made from");
  const CheckpointRows rows = parted_ ? given.sent_to(start_rank_, comm_) : CheckpointRows();
  const CheckpointRows& mine = parted_ ? rows : given;
  std::unordered_map<GlobalId, size_t> where;
  for (size_t k = 0; k < mine.size(); ++k) where[mine.gid[k]] = k;
  const int n = p.n_owned;
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.gid);
  std::vector<size_t> record(n);
  for (int i = 0; i < n; ++i) {
    const auto it = where.find(gid(i));
    if (it == where.end())
      throw CheckpointError(r.path() + ": no row for grain " + std::to_string(gid(i)) +
                            " (not a checkpoint of these grains)");
    record[i] = it->second;
  }
  // every owned field, by gid
  auto fill = [&](const std::string& name, auto& view) {
    const std::vector<double>& column = mine.column(name, r.path());
    auto h = Kokkos::create_mirror_view(view);
    Kokkos::deep_copy(h, view);
    const int width = std::remove_reference_t<decltype(view)>::rank == 1 ? 1 : static_cast<int>(h.extent(1));
    // (the file's width, the same on every rank, so that all of them refuse it together)
    if (mine.width(name) != width || column.size() != mine.size() * width)
      throw CheckpointError(r.path() + ": record 'grain." + name + "' has the wrong size");
    using T = typename std::remove_reference_t<decltype(view)>::non_const_value_type;
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < width; ++c) detail::entry(h, i, c) = static_cast<T>(column[record[i] * width + c]);
    Kokkos::deep_copy(view, h);
  };
  // a restart goes on with the grains' mean-square displacement references; a warm start sets its own
  p.tracks_msd = !warm && r.has("grain.msd_reference");
  p.reserve_owned_only(n);
  p.for_each_owned_field([&](const char* name, auto& view) { fill(name, view); });
  fill("x_at_build", p.x_at_build);
  // the history of the rows this rank owns, as a snapshot that the rebuilt list takes it from
  const std::vector<int>& lengths = mine.history_lengths;
  const std::vector<double>& entries = mine.history;
  std::vector<size_t> first(mine.size() + 1, 0);
  for (size_t k = 0; k < mine.size(); ++k) first[k + 1] = first[k] + lengths.at(k);
  if (entries.size() != 4 * first.back())
    throw CheckpointError(r.path() + ": record 'history.entries' has the wrong size");
  HistorySnapshot<memory_space, P>& snap = s.history;
  std::vector<int> offsets(n + 1, 0);
  for (int i = 0; i < n; ++i) offsets[i + 1] = offsets[i] + lengths[record[i]];
  snap.offsets = Kokkos::View<int*, memory_space>("HistorySnapshot::offsets", n + 1);
  snap.partner_gid = Kokkos::View<GlobalId*, memory_space>("HistorySnapshot::partner_gid", offsets[n]);
  snap.shear = typename HistorySnapshot<memory_space, P>::ShearView("HistorySnapshot::shear", offsets[n]);
  snap.n_rows = n;
  {
    auto o = Kokkos::create_mirror_view(snap.offsets);
    auto pg = Kokkos::create_mirror_view(snap.partner_gid);
    auto sh = Kokkos::create_mirror_view(snap.shear);
    for (int i = 0; i <= n; ++i) o(i) = offsets[i];
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < lengths[record[i]]; ++k) {
        const size_t e = 4 * (first[record[i]] + k);
        pg(offsets[i] + k) = static_cast<GlobalId>(entries[e]);
        for (int d = 0; d < 3; ++d) sh(offsets[i] + k, d) = entries[e + 1 + d];
      }
    }
    Kokkos::deep_copy(snap.offsets, o);
    Kokkos::deep_copy(snap.partner_gid, pg);
    Kokkos::deep_copy(snap.shear, sh);
  }
  const auto history_row = p.history_row;  // (the snapshot's rows are the grains in their order)
  Kokkos::parallel_for(
      "Checkpoint::history_rows", Kokkos::RangePolicy<ExecSpace>(s.space, 0, n),
      KOKKOS_LAMBDA(const int i) { history_row(i) = i; });
  restore_history(s.space, p, s.list, snap);
  s.history = HistorySnapshot<memory_space, P>();
  update_ghosts();
  s.space.fence();
}

template <class ExecSpace, Precision P>
HostParticles Simulation<ExecSpace, P>::local_to_host() const {
  require_finished_kick("local_to_host");
  const Particles<memory_space, P>& p = state_.particles;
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

template <class ExecSpace, Precision P>
HostParticles Simulation<ExecSpace, P>::to_host() const {
  require_finished_kick("to_host");
  return gather_particles(comm_, local_to_host());
}

template <class ExecSpace, Precision P>
void Simulation<ExecSpace, P>::check_initial_overlaps(const Scene& scene, const HostParticles& initial) const {
  const double deepest = max_overlap();
  if (deepest <= scene.particles.max_initial_overlap) return;
  // too deep: a rank holding such a pair finds it on the host and names it
  const SimulationState<ExecSpace, P>& s = state_;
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
  // the deepest pair of all ranks (the lowest rank's among equals), named on every rank with the
  // data-file lines of its grains, from the rank whose starting grains hold each
  const double deepest_pair = comm_.max(worst);
  const int holder = comm_.min(worst == deepest_pair ? comm_.rank() : comm_.size());
  const long a = comm_.max(comm_.rank() == holder ? static_cast<long>(worst_a) : -1L);
  const long b = comm_.max(comm_.rank() == holder ? static_cast<long>(worst_b) : -1L);
  if (!(deepest_pair > scene.particles.max_initial_overlap)) return;
  auto line_of = [&](long id) {
    long line = 0;
    for (size_t k = 0; k < initial.size(); ++k)
      if (static_cast<long>(initial.gid[k]) == id) line = std::max(line, initial.source_line[k]);
    return comm_.max(line);
  };
  const long line_a = line_of(a), line_b = line_of(b);
  std::ostringstream why;
  why << "particles " << a
      << (line_a > 0 ? " (" + scene.particles.lammps_data + ":" + std::to_string(line_a) + ")" : "") << " and " << b
      << (line_b > 0 ? " (line " + std::to_string(line_b) + ")" : "") << " overlap by " << deepest_pair
      << " of the smaller diameter, more than max_initial_overlap = " << scene.particles.max_initial_overlap;
  scene.fail("particles.max_initial_overlap", why.str());
}

}  // namespace bagnold
