#pragma once
// One chute simulation on one execution space: the velocity-Verlet time step over device data.
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "io/Checkpoint.hpp"
#include "base/Comm.hpp"
#include "scene/InitialState.hpp"
#include "engine/CheckpointRows.hpp"
#include "engine/EnergyLedger.hpp"
#include "engine/SimulationState.hpp"

namespace bagnold {

// A state that stopped being finite: which grain, at which step, what it held.
struct NumericalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Velocity-Verlet times half-kick and drift, Gear predict and correct; the rest is shared.
enum class Phase { HalfKick, Drift, Predict, Ghosts, Neighbors, Forces, Correct, Sampling, KickKickDrift, Count };
const char* phase_name(Phase p);

// Wall time per phase, with a fence so that asynchronous backends are timed honestly.
struct PhaseTimers {
  std::array<double, static_cast<int>(Phase::Count)> seconds{};
  double total() const {
    double t = 0;
    for (double s : seconds) t += s;
    return t;
  }
};

struct ThermoRow {
  long step = 0;
  double time = 0;
  double ke_trans = 0;
  double ke_rot = 0;
  long contacts = 0;
  double theta_degrees = 0;
  long moving = 0;          // grains that are not frozen
  double mean_z = 0;        // their mean height
  long grain_contacts = 0;  // contacts summed over moving grains (a moving pair counts twice)
  bool has_budget = false;  // run.energy_budget
  BudgetRow budget{};
  double coordination() const { return moving > 0 ? double(grain_contacts) / moving : 0.0; }
};

// How the starting grains are spread over the ranks: every rank holds all of them (`Whole`), or
// each holds a part, the parts in rank order making up the whole (`Part`: in the file's order,
// which sets the grains' order; `PartByGid`: a checkpoint's rows, ordered by gid).
enum class StartingShare { Whole, Part, PartByGid };

// Calls f(std::integral_constant<Precision, P>{}) for the precision p: where a run chooses, once,
// the storage its Simulation is compiled for. A mode this build does not compile is a SceneError.
template <class F>
decltype(auto) on_precision(Precision p, F&& f) {
  if constexpr (kAllPrecisions) {
    if (p == Precision::Float) return f(std::integral_constant<Precision, Precision::Float>{});
    if (p == Precision::Mixed) return f(std::integral_constant<Precision, Precision::Mixed>{});
  } else if (p != Precision::Double) {
    throw SceneError(kPrecisionNotBuilt);
  }
  return f(std::integral_constant<Precision, Precision::Double>{});
}

// P: the precision the grains and their contact history are stored and advanced in; the scene's
// run.precision must be P (on_precision above picks it).
template <class ExecSpace, Precision P = Precision::Double>
class Simulation {
 public:
  using memory_space = typename ExecSpace::memory_space;
  static constexpr Precision precision = P;

  // Validates what needs the particles (time step against the collision time, damping,
  // box size, initial overlaps, finite values) and throws SceneError before anything is
  // written. Settings given relative to the grains (steps_per_collision, restitution) are
  // resolved here for the lightest moving grains (Scene::resolve_for_grains).
  // With several ranks each rank keeps the grains in its block of the decomposition
  // (run.decomposition, or chosen from the box shape): from `initial` when every rank passes all
  // grains (`Whole`), or from what the others send it when each passes its part (`Part`,
  // `PartByGid`: then no rank holds more than its part and its block). Every call below is then
  // collective, and results (thermo, to_host) are global.
  Simulation(const Scene& scene, const HostParticles& initial, ExecSpace space = ExecSpace(), Comm comm = Comm::self(),
             StartingShare share = StartingShare::Whole);
  // The selected kernels point at this object's state: it stays where it was built.
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  // One time step (velocity-Verlet or Gear); with a sink, the force phase also accumulates the
  // contact stress; with run.energy_budget, every step books the energy terms. Throws NumericalError, naming the grain
  // and the step, as soon as a position is no longer finite (the skin check sees it every step, at no extra cost). With
  // leave_kick, velocity-Verlet's closing half-kick is left for the next step to do in the same pass as its own
  // half-kick and drift (one pass over the grains instead of three; the same bits), or for finish_kick: until then
  // velocities and spins are half a step behind, and thermo, to_host and write_checkpoint refuse to run (a
  // logic_error).
  void step(const ContactSink<memory_space>* stress = nullptr, bool leave_kick = false);
  void finish_kick();  // the closing half-kick a step left, if any
  void run(long steps) {
    for (long n = 0; n < steps; ++n) step(nullptr, true);
    finish_kick();
  }
  // Host-side work timed as the sampling phase (profiles, output).
  template <class F>
  void sampling(F&& f) {
    phase(Phase::Sampling, f);
  }

  // Every grain's state (each rank puts its own grains' rows in the writer, whose commit is
  // collective), its position at the last neighbor build and its contact history, with step,
  // time and angle. A Simulation made from particles_in_checkpoint() (every rank: Whole), or from
  // CheckpointRows::slice(...).particles() (each rank its slice: PartByGid), continues the same
  // run with read_checkpoint(), on any number of ranks: it rebuilds the neighbor list the run
  // had, from the build positions.
  void write_checkpoint(CheckpointWriter& w) const;
  // warm: the grains, velocities and contact history only, for a new run from another's state
  // (a warm start): the clock starts at step 0 and the angle is this scene's.
  void read_checkpoint(const CheckpointReader& r, bool warm = false);
  // The same from the rows this Simulation was made from (their particles() were its `initial`).
  void read_checkpoint(const CheckpointReader& r, const CheckpointRows& rows, bool warm = false);
  static HostParticles particles_in_checkpoint(const CheckpointReader& r);

  long step_count() const { return step_; }
  double time() const { return time_; }
  double theta_degrees() const { return theta_degrees_; }
  void set_theta(double degrees);

  ThermoRow thermo() const;  // also checks that no value has become NaN or infinite
  // The deepest contact overlap as a fraction of the smaller diameter, and the scene's warning level.
  double max_overlap() const;
  double overlap_warning() const { return overlap_warning_; }
  double dt() const { return state_.dt; }
  double collision_time() const { return t_col_; }  // of the lightest moving grains (Model L formula)
  double lightest_moving_mass() const { return lightest_moving_mass_; }  // what Scene::resolve_for_grains was given
  HostParticles to_host() const;        // every grain, on the root rank (no grains elsewhere)
  HostParticles local_to_host() const;  // this rank's grains
  const Comm& comm() const { return comm_; }
  const DomainGrid& decomposition() const { return state_.halo.grid(); }
  long total_grains() const { return total_grains_; }
  const PhaseTimers& timers() const { return timers_; }
  int neighbor_builds() const { return state_.list.builds; }
  const SkinFrame& skin_frame() const { return frame_; }  // the skin check's frame for the present list
  int n_owned() const { return state_.particles.n_owned; }

  const Box& box() const { return state_.box; }
  bool half_list() const { return state_.list.half; }
  long neighbor_slots() const { return state_.list.n_slots; }
  const HaloCounts& halo_counts() const { return state_.halo.counts(); }  // at the last rebuild

  // Depth profiles (src/engine/ProfileSampler.hpp) read the device state in place, timed as sampling.
  template <class Sampler>
  void sample_profiles(Sampler& sampler) {
    phase(Phase::Sampling, [&] { sampler.sample(state_); });
  }
  // Mean-square displacement of the grains between z_lo and z_hi since now (kernels/Profiles.hpp):
  // sets each owned grain's reference and returns this rank's count of bulk grains.
  long set_msd_reference(double length_y, double z_lo, double z_hi) {
    return bagnold::set_msd_reference(state_.space, state_.particles, length_y, z_lo, z_hi);
  }
  MsdSums msd_sums(double length_y) const { return bagnold::msd_sums(state_.space, state_.particles, length_y); }
  // A checkpoint written before the references travelled with the grains keeps them by gid.
  void adopt_msd_reference_by_gid(const CheckpointReader& r);

  // for tests and benchmarks (its velocities lag half a step while a kick is left: finish_kick)
  SimulationState<ExecSpace, P>& state() { return state_; }

 private:
  template <class F>
  auto phase(Phase p, F&& f) {
    const auto t0 = std::chrono::steady_clock::now();
    struct Stop {
      PhaseTimers& timers;
      Phase p;
      std::chrono::steady_clock::time_point t0;
      ExecSpace space;
      ~Stop() {
        space.fence();
        timers.seconds[static_cast<int>(p)] +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
    } stop{timers_, p, t0, state_.space};
    return f();
  }
  void require_finished_kick(const char* reader) const;
  bool needs_rebuild(double moved2) const;  // moved2 < 0: measured here (after Gear's prediction)
  std::string not_finite_message(int index) const;
  void stop_if_not_finite() const;  // collective: every rank throws the same NumericalError
  void rebuild_ghosts();
  void update_ghosts();
  void rebuild_neighbors(long positions_step);  // the step whose positions the list is built from
  void choose_skin_frame();
  const ContactSink<memory_space>* sink_for_step(const ContactSink<memory_space>* stress,
                                                 ContactSink<memory_space>& with_budget);
  void add_step_to_budget();
  void check_initial_overlaps(const Scene& scene, const HostParticles& initial) const;
  std::vector<std::uint8_t> frozen_flags(const Scene& scene, const HostParticles& initial, bool whole) const;
  void check_time_step(const Scene& scene, double m_min);
  void check_box_against_cutoff(const Scene& scene) const;
  int upload_owned_grains(const Scene& scene, const HostParticles& initial, const std::vector<std::uint8_t>& frozen,
                          const DomainGrid& grid, StartingShare share);

  Comm comm_ = Comm::self();
  long total_grains_ = 0;
  bool parted_ = false;          // started from parts (collectively: even a rank whose part is empty)
  std::vector<int> start_rank_;  // with a part: the rank each of its grains was sent to
  SimulationState<ExecSpace, P> state_;
  StepKernels<ExecSpace> kernels_;
  PhaseTimers timers_;
  long step_ = 0;
  double time_ = 0;
  double theta_degrees_ = 0;
  double g_ = 1;
  bool gear_ = false;
  bool kick_left_ = false;  // the last step left its closing half-kick (step's leave_kick)
  long rebuild_every_ = 0;
  SkinCheck skin_check_ = SkinCheck::MeanFlow;
  SkinFrame frame_;         // the skin check's frame for the present list (kernels/SkinFrame.hpp)
  long built_at_step_ = 0;  // the step whose positions the present list was built from
  double overlap_warning_ = 0.05;
  double t_col_ = 0;
  double lightest_moving_mass_ = INFINITY;
  bool budget_on_ = false;  // run.energy_budget
  EnergyLedger ledger_;     // this rank's account
};

}  // namespace bagnold
