#include "run/Run.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "base/AtomicFile.hpp"
#include "base/Version.hpp"
#include "engine/BuildInitialState.hpp"
#include "engine/MemoryTracker.hpp"
#include "engine/ParticleMessages.hpp"
#include "io/LammpsData.hpp"
#include "run/Summary.hpp"

namespace bagnold {

namespace {

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

std::string number_text(double x) {
  if (!std::isfinite(x)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
}

bool is_frozen_type(const Scene& scene, int type) {
  const std::vector<int>& t = scene.particles.frozen_types;
  return std::find(t.begin(), t.end(), type) != t.end();
}

// Highest point of the frozen grains (those of the frozen types): pile heights are measured from it.
double base_top(const HostParticles& p, const Scene& scene, const Comm& comm) {  // (of every rank's part)
  double top = -INFINITY;
  for (size_t i = 0; i < p.size(); ++i)
    if (is_frozen_type(scene, p.type[i])) top = std::max(top, p.x[i][2] + p.radius[i]);
  top = comm.max(top);
  return std::isfinite(top) ? top : 0.0;
}

// SIGINT/SIGTERM end the run at the next step boundary with a checkpoint.
volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int signal) { g_stop_signal = signal; }

class StopSignals {
 public:
  StopSignals() {
    g_stop_signal = 0;
    struct sigaction a {};
    a.sa_handler = on_stop_signal;
    sigemptyset(&a.sa_mask);
    sigaction(SIGINT, &a, &old_int_);
    sigaction(SIGTERM, &a, &old_term_);
  }
  ~StopSignals() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }

 private:
  struct sigaction old_int_ {
  }, old_term_{};
};

// The resolved scene without what a restart may change: steps, the output settings, the rank
// layout (checkpoints hold grains by global id), the rebuild criterion (a checkpoint keeps its
// frame, so it gives the same pairs at every step) and the steady-state judgement (which reads
// the trajectory but does not change it), except stop_when and sample_time, which end the run.
// Derived values (dt, gamma_n) follow the grains, not the scene.
std::vector<std::string> restart_fingerprint(const std::string& resolved) {
  std::vector<std::string> lines;
  std::istringstream in(resolved);
  std::string line, section;
  while (std::getline(in, line)) {
    const size_t note = line.find("  # ");
    if (note != std::string::npos) line.erase(note);
    if (line.rfind("[", 0) == 0) section = line;
    const bool judgement = section == "[steady]" && line.rfind("stop_when = ", 0) != 0 &&
                           line.rfind("sample_time = ", 0) != 0 && line != section;
    const bool output = section == "[output]" && line != section;
    if (line.rfind("# resolved", 0) != 0 && line.rfind("steps = ", 0) != 0 && !output && !judgement &&
        line.rfind("decomposition = ", 0) != 0 && line.rfind("skin_check = ", 0) != 0)
      lines.push_back(line);
  }
  return lines;
}

void check_same_scene(const Scene& scene, const CheckpointReader& r) {
  const std::vector<std::string> ours = restart_fingerprint(scene.resolved_toml());
  const std::vector<std::string> theirs = restart_fingerprint(r.get_string("driver.scene"));
  for (size_t k = 0; k < std::max(ours.size(), theirs.size()); ++k) {
    const std::string a = k < ours.size() ? ours[k] : "(nothing)";
    const std::string b = k < theirs.size() ? theirs[k] : "(nothing)";
    if (a != b)
      throw SceneError(scene.path + ": differs from the scene of checkpoint " + r.path() + " (scene has '" + a +
                       "', checkpoint '" + b +
                       "'); only run.steps, run.decomposition, run.skin_check, [output] and the [steady] judgement "
                       "settings may change on a restart");
  }
}

// A warm start takes another scene's grains: the dimension must be the same.
void check_same_dimension(const Scene& scene, const CheckpointReader& r) {
  const std::string theirs = r.get_string("driver.scene");
  const std::string line = "\ndimension = " + std::to_string(scene.dimension) + "\n";
  if (theirs.find(line) == std::string::npos)
    throw SceneError(scene.path + ": particles.warm_start = " + r.path() + " holds a run of another dimension than " +
                     std::to_string(scene.dimension));
}

void save_window(CheckpointWriter& w, size_t k, const ProfileWindow& p) {
  const std::string at = "window." + std::to_string(k) + ".";
  w.put(at + "numbers", std::vector<double>{p.t_start, p.t_end, p.theta, double(p.samples), double(p.has_stress)});
  const std::vector<const std::vector<double>*> fields = p.fields();
  for (size_t f = 0; f < fields.size(); ++f) w.put(at + std::to_string(f), *fields[f]);
  if (p.has_dissipation) {
    w.put(at + "dissipation_dashpots", p.dissipation_dashpots);
    w.put(at + "dissipation_friction", p.dissipation_friction);
    w.put(at + "dissipation_opened", p.dissipation_opened);
  }
}

ProfileWindow load_window(const CheckpointReader& r, size_t k) {
  const std::string at = "window." + std::to_string(k) + ".";
  ProfileWindow p;
  const std::vector<double> n = r.get<double>(at + "numbers");
  if (n.size() != 5) throw CheckpointError(r.path() + ": record '" + at + "numbers' has the wrong size");
  p.t_start = n[0], p.t_end = n[1], p.theta = n[2], p.samples = static_cast<long>(n[3]), p.has_stress = n[4] != 0;
  const std::vector<std::vector<double>*> fields = p.fields();
  for (size_t f = 0; f < fields.size(); ++f) *fields[f] = r.get<double>(at + std::to_string(f));
  if (r.has(at + "dissipation_dashpots")) {
    p.has_dissipation = true;
    p.dissipation_dashpots = r.get<double>(at + "dissipation_dashpots");
    p.dissipation_friction = r.get<double>(at + "dissipation_friction");
    p.dissipation_opened = r.get<double>(at + "dissipation_opened");
  }
  return p;
}

Scene at_starting_angle(const Scene& scene, bool restart) {
  Scene first = scene;  // the first segment of a tilt history sets the starting angle
  if (!scene.tilt.empty()) {
    const TiltSegment& g = scene.tilt.front();
    const double start = g.kind == TiltSegment::Kind::Ramp ? g.from : g.theta;
    if (std::isfinite(start)) first.theta_degrees = start;
  }
  if (restart) first.particles.position_jitter = 0;  // the checkpoint's positions are the run's own
  return first;
}

}  // namespace

ThermoFile::ThermoFile(const std::string& path, const std::vector<std::string>& rows_so_far) : path_(path) {
  if (!rows_so_far.empty()) {
    AtomicFile f(path);
    for (const std::string& row : rows_so_far) std::fputs(row.c_str(), f.handle());
    f.commit();
  }
  file_ = std::fopen(path.c_str(), rows_so_far.empty() ? "w" : "a");
  if (!file_) throw std::runtime_error(path + ": cannot write it: " + std::strerror(errno));
}

ThermoFile::~ThermoFile() {
  if (file_) std::fclose(file_);
}

void ThermoFile::add(const std::string& row) {
  if (std::fputs(row.c_str(), file_) < 0 || std::fflush(file_) != 0)
    throw std::runtime_error(path_ + ": cannot write it: " + std::strerror(errno));
}

// ---------------------------------------------------------------------------------- set-up

template <class ExecSpace, Precision P>
Run<ExecSpace, P>::Run(const Scene& scene, const RunOptions& options, const char* backend)
    : scene_(scene),
      options_(options),
      backend_(backend),
      comm_(options.comm),
      root_(options.comm.is_root()),
      restart_(options.restart_dir.empty()
                   ? nullptr
                   : std::make_unique<CheckpointReader>(
                         (std::filesystem::path(options.restart_dir) / "checkpoint.bin").string())),
      warm_(restart_ || scene.particles.warm_start.empty()
                ? nullptr
                : std::make_unique<CheckpointReader>(scene.particles.warm_start)),
      initial_(starting_state()),
      first_(at_starting_angle(scene, restart_ != nullptr || warm_ != nullptr)),
      schedule_(scene.run.steps, scene.run.thermo_every, scene.output.dump_every, scene.output.snapshot_every,
                scene.output.checkpoint_every),
      monitor_(scene.steady),
      tilt_(scene.tilt, first_.theta_degrees) {
  // validates the scene against its grains; throws before anything is written
  sim_ = std::make_unique<Simulation<ExecSpace, P>>(first_, initial_.particles, ExecSpace(), comm_, initial_.share);
  series_.budget = scene.run.energy_budget;
  if (restart_) {
    sim_->read_checkpoint(*restart_, initial_.rows);
    initial_.rows = CheckpointRows();
    CheckpointLoad load(*restart_);
    progress_.fields(load);
  } else if (warm_) {
    sim_->read_checkpoint(*warm_, initial_.rows, /*warm=*/true);
    initial_.rows = CheckpointRows();
    progress_.floor = warm_->get_value<double>("driver.floor");
    progress_.base_kind = initial_.base.kind;
    progress_.base = BaseNumbers::of(initial_.base);
  } else {
    progress_.floor = initial_.built ? initial_.base.top : base_top(initial_.particles, scene_, comm_);
    progress_.base_kind = initial_.base.kind;
    progress_.base = BaseNumbers::of(initial_.base);
  }
  prepare_output_folder();
  describe_run();
  make_profile_sampler();
  if (restart_)
    resume();
  else
    start_fresh();
}

template <class ExecSpace, Precision P>
Run<ExecSpace, P>::~Run() = default;

// This rank's part of the starting state: its slice of a checkpoint's rows, or its share of a
// new state (BuildInitialState.hpp); the Simulation hands every grain to the rank of its block.
template <class ExecSpace, Precision P>
InitialState Run<ExecSpace, P>::starting_state() {
  InitialState initial;
  const CheckpointReader* from = restart_ ? restart_.get() : warm_.get();
  if (from) {  // (a warm start: another run's state, its grains as its list was built from)
    restart_ ? check_same_scene(scene_, *from) : check_same_dimension(scene_, *from);
    std::string error;  // a damaged file may trouble some ranks' slices only: all stop together
    try {
      initial.rows = CheckpointRows::slice(*from, comm_);
      initial.particles = initial.rows.particles(from->get_value<Box>("sim.box"), from->path());
    } catch (const CheckpointError& e) {
      error = e.what();
    }
    error = comm_.first_message(error);
    if (!error.empty()) throw CheckpointError(error);
    initial.share = StartingShare::PartByGid;
    initial.base = from->get_value<BaseNumbers>("driver.base").report(from->get_string("driver.base_kind"));
    initial.built = restart_ ? scene_.built : !initial.base.kind.empty();
    return initial;
  }
  initial = build_initial_state<ExecSpace>(scene_, comm_);
  initial.built = scene_.built;
  return initial;
}

// Only the root writes files; the others compute and send it what it writes.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::prepare_output_folder() {
  out_ = restart_ && options_.out_dir.empty() ? std::filesystem::path(options_.restart_dir)
                                              : std::filesystem::path(scene_.output.dir);
  if (root_) {
    std::filesystem::create_directories(out_);
    std::filesystem::remove(out_ / "summary.txt");  // a folder holds a finished run only when summary.txt is there
    std::filesystem::remove(out_ / "run-summary.json");
  }
  Scene resolved = scene_;  // dt and gamma_n as the Simulation derived them from the grains
  resolved.resolve_for_grains(sim_->lightest_moving_mass());
  resolved_toml_ = resolved.resolved_toml();
  if (root_) {
    AtomicFile f((out_ / "config.resolved.toml").string());
    std::fprintf(f.handle(), "# written by %s\n", version_line().c_str());
    std::fputs(resolved_toml_.c_str(), f.handle());
    f.commit();
  }
  const DomainGrid& grid = sim_->decomposition();
  decomposition_ = std::to_string(grid.ranks[0]) + " x " + std::to_string(grid.ranks[1]);
  run_file_ = std::make_unique<RunFile>(out_.string());
  live_ = options_.progress && isatty(STDERR_FILENO);
}

// What the output files say of the run: the pile, its grains and its base.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::describe_run() {
  const Box& box = sim_->box();
  const int dim = scene_.dimension;
  const double area = dim == 3 ? box.length(0) * box.length(1) : box.length(0);
  const ThermoRow row = sim_->thermo();
  if (!restart_) progress_.row = row;  // a restart continues from the checkpoint's last row
  info_.name = scene_.name;
  info_.resolved_toml = resolved_toml_;
  info_.dimension = dim;
  info_.g = scene_.gravity;
  info_.area = area;
  info_.base_top = progress_.floor;
  info_.moving_grains = row.moving;
  info_.ranks = comm_.size();
  info_.decomposition = decomposition_;
  info_.precision = precision_name(P);
  // the first moving grain's diameter and density, of the lowest rank whose part has one
  const HostParticles& p = initial_.particles;
  double d = -INFINITY, density = -INFINITY;
  for (size_t i = 0; i < p.size(); ++i)
    if (!p.frozen[i] && !is_frozen_type(scene_, p.type[i])) {
      d = 2 * p.radius[i];
      density = p.mass[i] / (dim == 3 ? M_PI / 6 * d * d * d : M_PI / 4 * d * d);
      break;
    }
  const int holder = comm_.min(std::isfinite(d) ? comm_.rank() : comm_.size());
  d = comm_.max(comm_.rank() == holder ? d : -INFINITY);
  density = comm_.max(comm_.rank() == holder ? density : -INFINITY);
  if (std::isfinite(d)) info_.grain_diameter = d, info_.grain_density = density;
  info_.pile_H = row.moving * std::pow(info_.grain_diameter, dim - 1) / area;
  length_y_ = dim == 3 && box.periodic[1] ? box.length(1) : 0.0;
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::make_profile_sampler() {
  const ProfileSettings& ps = scene_.profiles;
  if (!ps.enabled()) return;
  ProfileGridShape shape;
  shape.dim = scene_.dimension;
  shape.bin_width = ps.bin_width;
  shape.z_lo = progress_.floor - 2.0 * info_.grain_diameter;
  const double top = progress_.floor + (ps.z_max > 0 ? ps.z_max : 2.5 * info_.pile_H + 5.0 * info_.grain_diameter);
  shape.n_bins = std::max(1, static_cast<int>(std::ceil((top - shape.z_lo) / ps.bin_width)));
  shape.gaussian = ps.method == ProfileSettings::Method::Gaussian;
  shape.width = ps.gaussian_width;
  sampler_ = std::make_unique<ProfileSampler<ExecSpace>>(ps, shape, info_.area, scene_.run.energy_budget);
  meta_.grid = shape;
  meta_.sample_every = ps.sample_every;
  meta_.window = ps.window;
  meta_.stress = ps.stress;
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::start_fresh() {
  if (root_) thermo_ = std::make_unique<ThermoFile>((out_ / "thermo.csv").string(), std::vector<std::string>{});
  if (warm_ && root_)
    std::printf("  warm start from %s: its grains, velocities and contact history at t = %.10g\n",
                warm_->path().c_str(), warm_->get_value<double>("sim.time"));
  std::string header = "step,time,ke_trans,ke_rot,contacts,theta,height,regime,coordination,msd_y,msd_z";
  if (series_.budget)
    for (const std::string& name : TimeSeries::budget_names()) header += "," + name;
  add_csv_line(header + "\n");
  record(progress_.row);
  const ProfileSettings& ps = scene_.profiles;
  if (sampler_ && ps.start == ProfileSettings::Start::Time && sim_->time() >= ps.start_time) start_sampling();
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::resume() {
  const CheckpointReader& r = *restart_;
  CheckpointLoad load(r);
  first_step_ = progress_.done + 1;
  if (root_) thermo_ = std::make_unique<ThermoFile>((out_ / "thermo.csv").string(), progress_.thermo_lines);
  series_.fields(load);
  const auto n_windows = r.get_value<std::uint64_t>("driver.windows");
  for (std::uint64_t k = 0; k < n_windows; ++k) windows_.push_back(load_window(r, k));
  monitor_.load(r);
  tilt_.load(r);
  if (sampler_) sampler_->load(r, comm_);
  msd_.grains = r.get_value<long>("msd.grains");
  if (msd_.grains > 0) {
    const std::vector<double> q = r.get<double>("msd.numbers");
    msd_.t0 = q.at(0), msd_.z_lo = q.at(1), msd_.z_hi = q.at(2);
    if (r.has("msd.yz")) sim_->adopt_msd_reference_by_gid(r);
  }
  if (root_) run_file_->drop_snapshots_after(progress_.done);
  if (root_)
    std::printf("  restarted from %s at step %ld (t = %.10g)\n", r.path().c_str(), progress_.done, sim_->time());
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::print_banner() const {
  if (!root_) return;
  const char* integrators[] = {"velocity-Verlet", "Gear predictor-corrector"};
  const DomainGrid& grid = sim_->decomposition();
  const Box& box = sim_->box();
  std::printf(
      "bagnold: %s, %dD, %ld grains, up to %ld steps of dt = %g = t_col/%.4g (%s, %s precision, %s list) on %s "
      "(%d threads) x %d ranks (%s blocks of %.4g x %.4g d)\n",
      scene_.name.c_str(), scene_.dimension, sim_->total_grains(), scene_.run.steps, sim_->dt(),
      sim_->collision_time() / sim_->dt(), integrators[static_cast<int>(scene_.run.integrator)], precision_name(P),
      sim_->half_list() ? "half" : "full", backend_, ExecSpace::concurrency(), comm_.size(), decomposition_.c_str(),
      box.length(0) / grid.ranks[0], box.length(1) / grid.ranks[1]);
  if (!options_.backend_pick.empty()) std::printf("  backend: %s\n", options_.backend_pick.c_str());
  if (initial_.built)
    std::printf(
        "  base: %s, %ld grains, top at z = %.4g, centres spread over %.4g d, areal fraction %.4g, coverage %.4g\n",
        initial_.base.kind.c_str(), initial_.base.grains, initial_.base.top, initial_.base.thickness,
        initial_.base.areal_fraction, initial_.base.coverage);
  std::fflush(stdout);
}

// ---------------------------------------------------------------------------------- the run

template <class ExecSpace, Precision P>
int Run<ExecSpace, P>::execute() {
  print_banner();
  StopSignals signals;
  wall_start_ = last_display_ = last_checkpoint_ = now_seconds();
  memory::reset_peak();  // the peak of the time-stepping loop, with everything it starts from
  try {
    for (long k = first_step_; k <= scene_.run.steps; ++k) {
      const DueOutputs due = step(k);
      if (due.sample) sample_profiles();
      if (due.thermo) write_thermo_row();
      if (due.dump) write_dump(k);
      if (due.snapshot) write_snapshot();
      if (due.checkpoint) write_run_file(nullptr), write_checkpoint();
      const bool stop =
          sim_->time() >= progress_.stop_at - 0.5 * sim_->dt();  // a thermo row may have brought it forward
      show_progress(k, stop);
      if (due.thermo) print_estimate(k);
      if (stop) {
        if (!due.thermo) record(progress_.row = sim_->thermo());
        break;
      }
      // mpirun passes a signal to every rank, not necessarily at the same step: they agree at the
      // next thermo row (one more global synchronisation per step would slow every step)
      const int signal = comm_.size() == 1 ? g_stop_signal
                         : due.thermo      ? static_cast<int>(comm_.max(static_cast<long>(g_stop_signal)))
                                           : 0;
      if (signal != 0) return stop_on_signal(signal, k);
    }
  } catch (const NumericalError& e) {
    thermo_.reset();  // the rows up to the failure stay: they show how it went wrong
    if (scene_.output.checkpoints()) {
      // the failing state, for inspection; checkpoint.bin still holds the last good one
      write_checkpoint("emergency-checkpoint.bin");
      throw NumericalError(std::string(e.what()) + "\n  the failing state is in " +
                           (out_ / "emergency-checkpoint.bin").string() +
                           "; the last good checkpoint (if one was due) is " + (out_ / "checkpoint.bin").string());
    }
    throw;
  }
  const double wall = now_seconds() - wall_start_;
  if (live_ && root_) std::fprintf(stderr, "\n");
  finish();
  const Summary s = summary(wall);
  if (!root_) return 0;
  s.write(out_.string());
  std::printf("%s", s.text().c_str());
  std::printf("results in %s/ (thermo.csv, run.h5, run.xmf, summary.txt, config.resolved.toml%s%s)\n",
              out_.string().c_str(), scene_.output.dump_final ? ", final.dump, final.data" : "",
              scene_.output.checkpoints() ? ", checkpoint.bin" : "");
  if (sampler_) std::printf("profile windows: %zu (bagnold analyze %s)\n", windows_.size(), out_.string().c_str());
  return 0;
}

// The tilt, one time step, and what is due after it, with the closing half-kick done when an
// output reads velocities.
template <class ExecSpace, Precision P>
DueOutputs Run<ExecSpace, P>::step(long k) {
  if (!scene_.tilt.empty()) {
    const double theta = tilt_.update(sim_->time(), monitor_);
    if (theta != sim_->theta_degrees()) sim_->set_theta(theta);
  }
  DueOutputs due = schedule_.at(k);
  due.checkpoint = due.checkpoint || (due.thermo && checkpoint_clock_due());
  due.sample = sampler_ && sampler_->due(k);
  memory::begin_step();
  sim_->step(due.sample ? sampler_->stress_sink() : nullptr, /*leave_kick=*/true);
  memory::end_step();
  progress_.done = k;
  due.stop = sim_->time() >= progress_.stop_at - 0.5 * sim_->dt();
  due.signal = g_stop_signal != 0;
  if (due.needs_finished_kick()) sim_->finish_kick();
  return due;
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::sample_profiles() {
  sim_->sample_profiles(*sampler_);
  if (!sampler_->window_full(sim_->time(), sim_->dt())) return;
  windows_.push_back(sampler_->finish_window(sim_->time(), sim_->theta_degrees(), scene_.dimension, comm_));
  sim_->sampling([&] { write_run_file(nullptr); });
}

// A thermo row; the first time the flow reaches stop_when, the steady-state sampling starts and
// the run's end is set sample_time later.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::write_thermo_row() {
  record(progress_.row = sim_->thermo());
  const ProfileSettings& ps = scene_.profiles;
  if (!progress_.settled && tilt_.finished() && flow_reached()) {
    progress_.settled = true;
    progress_.stop_at = sim_->time() + scene_.steady.sample_time;
    progress_.ended = std::string("stop_when: ") + regime_name(monitor_.regime()) +
                      " at t = " + number_text(sim_->time()) +
                      ", then sample_time = " + number_text(scene_.steady.sample_time);
    if (ps.start == ProfileSettings::Start::Steady) start_sampling();
  }
  if (sampler_ && ps.start == ProfileSettings::Start::Time && sim_->time() >= ps.start_time - 0.5 * sim_->dt())
    start_sampling();
}

template <class ExecSpace, Precision P>
bool Run<ExecSpace, P>::flow_reached() const {
  using StopWhen = SteadySettings::StopWhen;
  const FlowRegime r = monitor_.regime();
  // steady without a break for a whole window after the first one that found no trend: one
  // window at the edge of the trend test's confidence is not enough to stop a run on
  const bool steady =
      r == FlowRegime::Steady && sim_->time() - monitor_.steady_since() >= 2 * scene_.steady.window * (1 - 1e-9);
  switch (scene_.steady.stop_when) {
    case StopWhen::Steady: return steady;
    case StopWhen::Stopped: return r == FlowRegime::NoFlow;
    case StopWhen::Settled: return steady || r == FlowRegime::NoFlow;
    default: return false;
  }
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::start_sampling() {
  if (!sampler_ || sampler_->started()) return;
  sampler_->start(sim_->time());
  const double floor = progress_.floor;
  const double height = progress_.row.mean_z - floor;  // mean height of the moving grains: about half the pile's
  msd_.t0 = sim_->time(), msd_.z_lo = floor + 0.5 * height, msd_.z_hi = floor + 1.5 * height;
  msd_.grains = comm_.sum(sim_->set_msd_reference(length_y_, msd_.z_lo, msd_.z_hi));
  series_.msd_t0 = msd_.t0, series_.msd_z_lo = msd_.z_lo, series_.msd_z_hi = msd_.z_hi,
  series_.msd_grains = msd_.grains;
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::write_dump(long k) const {
  const HostParticles all = sim_->to_host();
  if (root_) write_lammps_dump((out_ / ("dump." + std::to_string(k) + ".txt")).string(), k, all);
}

// Every rank writes its own grains' rows of the snapshot file; the root then links it in run.h5.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::write_snapshot() {
  const Snapshot mine = snapshot();
  sim_->sampling([&] {
    run_file_->write_snapshot(mine, comm_);
    write_run_file(nullptr);
  });
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::write_run_file(const Snapshot* snapshot) {
  if (root_) run_file_->write(info_, series_, sampler_ ? &meta_ : nullptr, windows_, snapshot);
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::write_checkpoint(const char* name) {
  CheckpointWriter w;
  CheckpointSave save(w);
  w.put_string("driver.scene", resolved_toml_);
  w.put_value("driver.box", sim_->box());
  progress_.fields(save);
  series_.fields(save);
  w.put_value("driver.windows", static_cast<std::uint64_t>(windows_.size()));
  for (size_t k = 0; k < windows_.size(); ++k) save_window(w, k, windows_[k]);
  monitor_.save(w);
  tilt_.save(w);
  if (sampler_) sampler_->save(w, comm_);
  w.put_value("msd.grains", msd_.grains);  // (each grain's reference is in grain.msd_reference)
  if (msd_.grains > 0) w.put("msd.numbers", std::vector<double>{msd_.t0, msd_.z_lo, msd_.z_hi});
  sim_->write_checkpoint(w);  // collective: every rank's grains reach the root's writer
  w.commit((out_ / name).string(), comm_);
  last_checkpoint_ = now_seconds();
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::show_progress(long k, bool last) {
  if (!live_ || !root_) return;
  const double now = now_seconds();
  if (now - last_display_ <= 0.25 && k != scene_.run.steps && !last) return;
  last_display_ = now;
  const double rate = (k - first_step_ + 1) / (now - wall_start_);
  std::fprintf(stderr, "\r  step %ld/%ld  t = %.4g  theta = %.3g  %.0f steps/s  ETA %s  KE = %.6g  %s   ", k,
               scene_.run.steps, sim_->time(), sim_->theta_degrees(), rate,
               format_duration((scene_.run.steps - k) / rate).c_str(), progress_.row.ke_trans,
               regime_name(monitor_.regime()));
  std::fflush(stderr);
}

// output.checkpoint_minutes since the last checkpoint (asked at thermo rows: every rank gets
// the root's answer, so that all of them write it at the same step).
template <class ExecSpace, Precision P>
bool Run<ExecSpace, P>::checkpoint_clock_due() const {
  if (scene_.output.checkpoint_minutes <= 0) return false;
  long due = now_seconds() - last_checkpoint_ >= 60.0 * scene_.output.checkpoint_minutes;
  if (comm_.size() > 1) due = comm_.max(root_ ? due : 0L);
  return due != 0;
}

// Once the run has stepped for 10 s: its wall time at the rate so far (a pile that flows faster
// or slower later changes it; runs that end on their own end sooner).
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::print_estimate(long k) {
  if (estimate_printed_ || !root_) return;
  const double elapsed = now_seconds() - wall_start_;
  if (elapsed < 10.0 || k >= scene_.run.steps) return;
  estimate_printed_ = true;
  const double rate = (k - first_step_ + 1) / elapsed;
  std::printf(
      "  estimated: %.3g atom-steps in all, about %s more at %.3g atom-steps/s (the rate of the first %ld steps)\n",
      double(scene_.run.steps) * sim_->total_grains(), format_duration((scene_.run.steps - k) / rate).c_str(),
      rate * sim_->total_grains(), k - first_step_ + 1);
  std::fflush(stdout);
}

// A checkpoint at a step boundary; thermo.csv and run.h5 as they stand; no summary.txt.
template <class ExecSpace, Precision P>
int Run<ExecSpace, P>::stop_on_signal(int signal, long k) {
  write_run_file(nullptr);
  write_checkpoint();
  thermo_.reset();
  if (live_ && root_) std::fprintf(stderr, "\n");
  const char* name = signal == SIGINT ? "SIGINT" : "SIGTERM";
  if (root_)
    std::fprintf(stderr, "bagnold: %s at step %ld: checkpoint written to %s; continue with: bagnold run --restart %s\n",
                 name, k, (out_ / "checkpoint.bin").c_str(), out_.c_str());
  return 128 + signal;
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::finish() {
  thermo_.reset();
  if (scene_.output.dump_final) {
    const HostParticles final_state = sim_->to_host();
    const std::string title = "bagnold " + scene_.name + " at step " + std::to_string(sim_->step_count()) +
                              ", t = " + number_text(sim_->time());
    if (root_) write_lammps_dump((out_ / "final.dump").string(), sim_->step_count(), final_state);
    if (root_) write_lammps_data((out_ / "final.data").string(), title, final_state);
  }
  write_run_file(nullptr);
  if (scene_.output.checkpoints()) write_checkpoint();  // (a warm start or a longer run continues from it)
}

// ---------------------------------------------------------------------------------- records

// A thermo row: the overlap monitor, the regime monitor, the run.h5 series and thermo.csv.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::record(const ThermoRow& r) {
  // a warning the first time the scene's level is passed, and again each time the deepest
  // overlap seen doubles
  const double overlap = sim_->max_overlap();
  if (overlap > sim_->overlap_warning() && overlap > 2 * max_overlap_) {
    ++overlap_warnings_;
    if (root_)
      std::fprintf(stderr,
                   "%sbagnold: warning: step %ld: a contact overlaps by %.3g of the smaller diameter, above "
                   "run.overlap_warning = %g (dt = t_col/%.3g); forces that deep are outside the contact model\n",
                   live_ ? "\n" : "", r.step, overlap, sim_->overlap_warning(), sim_->collision_time() / sim_->dt());
  }
  max_overlap_ = std::max(max_overlap_, overlap);
  const double floor = progress_.floor;
  const double per_grain = r.moving > 0 ? (r.ke_trans + r.ke_rot) / r.moving : 0.0;
  monitor_.add({r.time, per_grain, r.mean_z - floor});
  const MsdSums mine = sim_->msd_sums(length_y_);
  double sums[4] = {mine.y, mine.z, mine.yy, mine.zz};
  comm_.sum_in_place(sums, 4);
  const MeanSquareDisplacement d = msd_.grains > 0 ? MsdSums{sums[0], sums[1], sums[2], sums[3]}.of(msd_.grains)
                                                   : MeanSquareDisplacement{std::nan(""), std::nan("")};
  std::vector<double> values = {double(r.step),   r.time,          r.ke_trans,       r.ke_rot, double(r.contacts),
                                r.coordination(), r.theta_degrees, r.mean_z - floor, d.y,      d.z};
  std::vector<double> budget;
  if (series_.budget) {
    const BudgetRow& b = r.budget;
    budget = {b.elastic, b.work_gravity, b.normal_damping, b.tangential_damping, b.friction, b.opened,
              b.hertz,   b.turn,         b.closure};
    values.insert(values.end(), budget.begin(), budget.end());
  }
  const auto columns = series_.columns();
  for (size_t k = 0; k < values.size(); ++k) columns[k]->push_back(values[k]);
  char line[512];
  std::snprintf(line, sizeof line, "%ld,%.10g,%.12g,%.12g,%ld,%.10g,%.8g,%s,%.8g,%.8g,%.8g", r.step, r.time, r.ke_trans,
                r.ke_rot, r.contacts, r.theta_degrees, r.mean_z - floor, regime_name(monitor_.regime()),
                r.coordination(), d.y, d.z);
  std::string text = line;
  for (double value : budget) {
    std::snprintf(line, sizeof line, ",%.12g", value);
    text += line;
  }
  add_csv_line(text + "\n");
}

template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::add_csv_line(const std::string& line) {
  progress_.thermo_lines.push_back(line);
  if (thermo_) thermo_->add(line);
}

template <class ExecSpace, Precision P>
Snapshot Run<ExecSpace, P>::snapshot() const {  // this rank's grains
  const HostParticles h = sim_->local_to_host();
  Snapshot s;
  s.step = sim_->step_count();
  s.time = sim_->time();
  for (size_t i = 0; i < h.size(); ++i) {
    s.id.push_back(static_cast<std::int64_t>(h.gid[i]));
    s.type.push_back(h.type[i]);
    s.radius.push_back(h.radius[i]);
    for (int d = 0; d < 3; ++d) {
      s.x.push_back(h.x[i][d]);
      s.v.push_back(h.v[i][d]);
      s.omega.push_back(h.omega[i][d]);
    }
  }
  return s;
}

// summary.txt. Collective: every rank adds its counts; the phase timers are the root's.
template <class ExecSpace, Precision P>
Summary Run<ExecSpace, P>::summary(double wall) const {
  const long n = sim_->total_grains();
  const long steps_here = progress_.done - first_step_ + 1;
  Summary s;
  s.add("scene", scene_.path);
  s.add("version", kVersion);
  s.add("commit", kCommit);
  s.add("backend", std::string(backend_) + " (" + std::to_string(ExecSpace::concurrency()) + " threads)");
  if (!options_.backend_pick.empty()) s.add("backend_pick", options_.backend_pick);
  s.add("precision", precision_name(P));
  s.add("grains", n);
  s.add("steps", steps_here);
  s.add("wall_seconds", "%.3f", wall);
  s.add("ranks", comm_.size());
  s.add("decomposition", decomposition_);
  add_halo(s);
  s.add("steps_per_second", "%.1f", steps_here / wall);
  s.add("atom_steps_per_second", "%.4g", double(steps_here) * n / wall);
  add_neighbors_and_memory(s);
  for (int p = 0; p < static_cast<int>(Phase::Count); ++p)
    s.add(std::string("seconds_") + phase_name(static_cast<Phase>(p)), "%.3f", sim_->timers().seconds[p]);
  if (comm_.size() > 1)  // the same phases on the slowest rank: the others wait for it at the next message
    for (int p = 0; p < static_cast<int>(Phase::Count); ++p)
      s.add(std::string("slowest_rank_seconds_") + phase_name(static_cast<Phase>(p)), "%.3f",
            comm_.max(sim_->timers().seconds[p]));
  const ThermoRow& row = progress_.row;
  s.add("final_ke_trans", "%.12g", row.ke_trans);
  s.add("final_ke_rot", "%.12g", row.ke_rot);
  s.add("final_contacts", row.contacts);
  s.add("dimension", scene_.dimension);
  s.add("moving_grains", row.moving);
  if (initial_.built) {
    const BaseReport& b = initial_.base;
    const double area = scene_.dimension == 3 ? scene_.pile.length * scene_.pile.width : scene_.pile.length;
    s.add_number("pile_H", row.moving * std::pow(scene_.pile.diameter, scene_.dimension - 1) / area);
    s.add("base_kind", b.kind);
    s.add("base_grains", b.grains);
    s.add_number("base_top", b.top);
    s.add_number("base_thickness", b.thickness);
    s.add_number("base_areal_fraction", b.areal_fraction);
    s.add_number("base_coverage", b.coverage);
    s.add("base_settle_steps", b.settle_steps);
  }
  s.add("dt", "%.10g", sim_->dt());
  s.add("steps_per_collision", "%.6g", sim_->collision_time() / sim_->dt());
  s.add("max_overlap", "%.6g", max_overlap_);
  s.add("overlap_warnings", overlap_warnings_);
  s.add("profile_windows", static_cast<long>(windows_.size()));
  add_flow_state(s);
  return s;
}

// The halo at the last rebuild, summed over ranks: what perf/mpi_scaling's model counts.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::add_halo(Summary& s) const {
  const HaloCounts& h = sim_->halo_counts();
  long counts[4] = {h.ghosts_local, h.ghosts_remote, h.messages, h.migrated_total};
  comm_.sum_in_place(counts, 4);
  s.add("ghosts_local", counts[0]);
  s.add("ghosts_remote", counts[1]);
  s.add("halo_messages_per_step", counts[2]);
  s.add("halo_bytes_per_step", counts[1] * kGhostMoving * 8);
  s.add("migrated_grains", counts[3]);
}

// The neighbor list and the Kokkos allocations (engine/MemoryTracker.hpp), summed over ranks.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::add_neighbors_and_memory(Summary& s) const {
  const long n = sim_->total_grains();
  s.add("neighbor_builds", sim_->neighbor_builds());
  s.add("skin_check", scene_.run.rebuild_every > 0                   ? "none (rebuild_every)"
                      : scene_.run.skin_check == SkinCheck::MeanFlow ? "mean_flow"
                                                                     : "displacement");
  long totals[2] = {static_cast<long>(memory::peak_bytes()), sim_->neighbor_slots()};
  comm_.sum_in_place(totals, 2);
  s.add("neighbor_list", sim_->half_list() ? "half" : "full");
  s.add("neighbor_slots_per_grain", "%.3f", double(totals[1]) / n);
  if (!memory::tracking()) return;
  s.add("memory_peak_bytes", totals[0]);
  s.add("memory_bytes_per_grain", "%.1f", double(totals[0]) / n);
  // the largest rank's peak: what weak scaling must keep flat (perf/memory_scaling)
  s.add("memory_peak_bytes_rank_max", comm_.max(static_cast<long>(memory::peak_bytes())));
  std::string labels;  // this rank's
  for (const auto& [label, bytes] : memory::peak_by_label())
    labels += (labels.empty() ? "" : ", ") + label + " " + std::to_string(bytes);
  s.add("memory_at_peak", labels);
  long copies[2] = {static_cast<long>(memory::step_copies()), static_cast<long>(memory::step_copy_bytes())};
  comm_.sum_in_place(copies, 2);
  s.add("host_device_copies", copies[0]);
  s.add("host_device_bytes", copies[1]);
}

// How the run ended and the flow's state: regime, steady-state time, the tilt history's events.
template <class ExecSpace, Precision P>
void Run<ExecSpace, P>::add_flow_state(Summary& s) const {
  s.add("steps_done", progress_.done);
  s.add_number("final_time", sim_->time());
  s.add("ended", progress_.ended);
  s.add_number("final_theta", sim_->theta_degrees());
  s.add_number("final_height", progress_.row.mean_z - progress_.floor);
  s.add("regime", regime_name(monitor_.regime()));
  s.add("regime_reason", monitor_.reason());
  s.add_number("steady_time", monitor_.steady_since());
  s.add_number("theta_stop", tilt_.theta_stop());
  s.add_number("theta_flow", tilt_.theta_flow());
  for (const TiltSegment& g : scene_.tilt)
    if (g.kind == TiltSegment::Kind::Scan) {
      s.add_number("scan_step", g.step);  // theta_flow - theta_stop > step: hysteresis
      break;
    }
  for (const std::string& e : tilt_.events()) s.add("tilt_event", e);
}

#ifdef KOKKOS_ENABLE_SERIAL
template class Run<Kokkos::Serial, Precision::Double>;
#if BAGNOLD_ALL_PRECISIONS
template class Run<Kokkos::Serial, Precision::Mixed>;
template class Run<Kokkos::Serial, Precision::Float>;
#endif
#endif
#ifdef KOKKOS_ENABLE_OPENMP
template class Run<Kokkos::OpenMP, Precision::Double>;
#if BAGNOLD_ALL_PRECISIONS
template class Run<Kokkos::OpenMP, Precision::Mixed>;
template class Run<Kokkos::OpenMP, Precision::Float>;
#endif
#endif
#ifdef KOKKOS_ENABLE_CUDA
template class Run<Kokkos::Cuda, Precision::Double>;
#if BAGNOLD_ALL_PRECISIONS
template class Run<Kokkos::Cuda, Precision::Mixed>;
template class Run<Kokkos::Cuda, Precision::Float>;
#endif
#endif

}  // namespace bagnold
