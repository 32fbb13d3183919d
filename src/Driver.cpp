#include "Driver.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <csignal>
#include <memory>
#include <sstream>

#include "AtomicFile.hpp"
#include "Checkpoint.hpp"
#include "CheckpointViews.hpp"
#include "Comm.hpp"
#include "ParticleMessages.hpp"
#include "ProfileSampler.hpp"
#include "RunFile.hpp"
#include "BuildInitialState.hpp"
#include "FlowRegime.hpp"
#include "MemoryTracker.hpp"
#include "Simulation.hpp"
#include "TiltSchedule.hpp"

namespace bagnold {

namespace {

void write_text(const std::string& path, const std::string& text) {
  AtomicFile f(path);
  std::fputs(text.c_str(), f.handle());
  f.commit();
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

// Highest point of the frozen grains (those of the frozen types): pile heights are measured from it.
double base_top(const HostParticles& p, const std::vector<int>& frozen_types) {
  double top = 0;
  bool any = false;
  for (size_t i = 0; i < p.size(); ++i)
    if (std::find(frozen_types.begin(), frozen_types.end(), p.type[i]) != frozen_types.end())
      top = any ? std::max(top, p.x[i][2] + p.radius[i]) : p.x[i][2] + p.radius[i], any = true;
  return top;
}

std::string number_text(double x) {
  if (!std::isfinite(x)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return buf;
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
  struct sigaction old_int_ {}, old_term_ {};
};

// The resolved scene without what a restart may change (steps, output folder, the scene's path).
std::vector<std::string> restart_fingerprint(const std::string& resolved) {
  std::vector<std::string> lines;
  std::istringstream in(resolved);
  std::string line;
  while (std::getline(in, line)) {
    const size_t note = line.find("  # ");  // derived values (dt, gamma_n) follow the grains, not the scene
    if (note != std::string::npos) line.erase(note);
    // the rank layout may change too: checkpoints hold grains by global id, not by rank; and the
    // rebuild criterion, which gives the same pairs at every step (a checkpoint keeps its frame)
    if (line.rfind("# resolved", 0) != 0 && line.rfind("steps = ", 0) != 0 && line.rfind("dir = ", 0) != 0 &&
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
                       "', checkpoint '" + b + "'); only run.steps, run.decomposition, run.skin_check and output.dir may change on a restart");
  }
}

void save_window(CheckpointWriter& w, size_t k, const ProfileWindow& p) {
  const std::string at = "window." + std::to_string(k) + ".";
  w.put(at + "numbers", std::vector<double>{p.t_start, p.t_end, p.theta, double(p.samples), double(p.has_stress)});
  const std::vector<const std::vector<double>*> fields = {&p.z, &p.phi, &p.rho, &p.number, &p.vx, &p.vy, &p.vz,
      &p.shear_rate, &p.T_x, &p.T_y, &p.T_z, &p.T, &p.coordination, &p.stress_contact, &p.stress_kinetic, &p.stress};
  for (size_t f = 0; f < fields.size(); ++f) w.put(at + std::to_string(f), *fields[f]);
}

ProfileWindow load_window(const CheckpointReader& r, size_t k) {
  const std::string at = "window." + std::to_string(k) + ".";
  ProfileWindow p;
  const std::vector<double> n = r.get<double>(at + "numbers");
  if (n.size() != 5) throw CheckpointError(r.path() + ": record '" + at + "numbers' has the wrong size");
  p.t_start = n[0], p.t_end = n[1], p.theta = n[2], p.samples = static_cast<long>(n[3]), p.has_stress = n[4] != 0;
  const std::vector<std::vector<double>*> fields = {&p.z, &p.phi, &p.rho, &p.number, &p.vx, &p.vy, &p.vz,
      &p.shear_rate, &p.T_x, &p.T_y, &p.T_z, &p.T, &p.coordination, &p.stress_contact, &p.stress_kinetic, &p.stress};
  for (size_t f = 0; f < fields.size(); ++f) *fields[f] = r.get<double>(at + std::to_string(f));
  return p;
}

// BaseReport without its name, as one checkpoint record.
struct BaseNumbers {
  long grains = 0, settle_steps = 0;
  double top = 0, thickness = 0, areal_fraction = 0, coverage = 0;
  static BaseNumbers of(const BaseReport& b) {
    return {b.grains, b.settle_steps, b.top, b.thickness, b.areal_fraction, b.coverage};
  }
  BaseReport report(const std::string& kind) const {
    BaseReport b;
    b.kind = kind, b.grains = grains, b.settle_steps = settle_steps, b.top = top, b.thickness = thickness;
    b.areal_fraction = areal_fraction, b.coverage = coverage;
    return b;
  }
};

// The base report as bytes, so that every rank holds the root's.
void broadcast_base(const Comm& comm, BaseReport& b) {
  if (comm.size() == 1) return;
  BaseNumbers numbers = BaseNumbers::of(b);
  std::vector<char> bytes;
  append_bytes(bytes, &numbers, 1);
  comm.broadcast(bytes);
  std::memcpy(&numbers, bytes.data(), sizeof numbers);
  std::string kind = b.kind;
  comm.broadcast(kind);
  b = numbers.report(kind);
}

// Reference positions of the mean-square displacement for every gid on every rank (each rank
// set those of its own grains, zeros elsewhere), so that grains may change rank afterwards.
template <class M>
void share_msd_reference(const Comm& comm, MsdReference<M>& msd) {
  msd.grains = comm.sum(msd.grains);
  if (comm.size() == 1) return;
  auto yz = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), msd.yz);
  auto bulk = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), msd.bulk);
  std::vector<double> values(yz.data(), yz.data() + yz.size());
  std::vector<double> flags(bulk.extent(0));
  for (size_t g = 0; g < flags.size(); ++g) flags[g] = bulk(g);
  comm.sum_in_place(values.data(), values.size());
  comm.sum_in_place(flags.data(), flags.size());
  std::copy(values.begin(), values.end(), yz.data());
  for (size_t g = 0; g < flags.size(); ++g) bulk(g) = flags[g] != 0;
  Kokkos::deep_copy(msd.yz, yz);
  Kokkos::deep_copy(msd.bulk, bulk);
}

template <class ExecSpace>
int run_on(const Scene& scene, const RunOptions& options, const char* backend) {
  using M = typename ExecSpace::memory_space;
  const Comm& comm = options.comm;
  const bool root = comm.is_root();
  std::unique_ptr<CheckpointReader> restart;
  if (!options.restart_dir.empty()) {
    restart = std::make_unique<CheckpointReader>((std::filesystem::path(options.restart_dir) / "checkpoint.bin").string());
    check_same_scene(scene, *restart);
  }
  InitialState initial;
  if (restart) {
    initial.particles = Simulation<ExecSpace>::particles_in_checkpoint(*restart);
    initial.built = scene.built;
    initial.base = restart->get_value<BaseNumbers>("driver.base").report(restart->get_string("driver.base_kind"));
  } else {
    // the root makes the starting state (a random-packing base settles first) and hands it to
    // every rank, so that all of them cut the same grains into blocks
    std::string error;
    if (root) {
      try {
        initial = build_initial_state<ExecSpace>(scene);
      } catch (const SceneError& e) {
        error = e.what();
      }
    }
    error = comm.first_message(error);
    if (!error.empty()) throw SceneError(error);
    initial.built = scene.built;
    broadcast_particles(comm, initial.particles);
    broadcast_base(comm, initial.base);
  }
  Scene first = scene;  // the first segment of a tilt history sets the starting angle
  if (!scene.tilt.empty()) {
    const TiltSegment& g = scene.tilt.front();
    const double start = g.kind == TiltSegment::Kind::Ramp ? g.from : g.theta;
    if (std::isfinite(start)) first.theta_degrees = start;
  }
  if (restart) first.particles.position_jitter = 0;  // the checkpoint's positions are the run's own
  Simulation<ExecSpace> sim(first, initial.particles, ExecSpace(), comm);  // validates; throws before anything is written
  if (restart) sim.read_checkpoint(*restart);
  const double floor = restart ? restart->get_value<double>("driver.floor")
                       : initial.built ? initial.base.top
                                       : base_top(initial.particles, scene.particles.frozen_types);

  const std::filesystem::path out = restart && options.out_dir.empty() ? std::filesystem::path(options.restart_dir)
                                                                         : std::filesystem::path(scene.output.dir);
  // only the root writes files; the others compute and send it what it writes
  if (root) {
    std::filesystem::create_directories(out);
    std::filesystem::remove(out / "summary.txt");  // a folder holds a finished run only when summary.txt is there
  }
  Scene resolved = scene;  // dt and gamma_n as the Simulation derived them from the grains
  resolved.resolve_for_grains(sim.lightest_moving_mass());
  const std::string resolved_toml = resolved.resolved_toml();
  if (root) write_text((out / "config.resolved.toml").string(), resolved_toml);
  const DomainGrid& grid = sim.decomposition();
  const std::string decomposition = std::to_string(grid.ranks[0]) + " x " + std::to_string(grid.ranks[1]);

  // ---- what the output files describe
  const Box& box = sim.state().box;
  const int dim = scene.dimension;
  const double area = dim == 3 ? box.length(0) * box.length(1) : box.length(0);
  ThermoRow row = sim.thermo();
  RunInfo info;
  info.name = scene.name;
  info.resolved_toml = resolved_toml;
  info.dimension = dim;
  info.g = scene.gravity;
  info.area = area;
  info.base_top = floor;
  info.moving_grains = row.moving;
  info.ranks = comm.size();
  info.decomposition = decomposition;
  {
    const HostParticles& p = initial.particles;
    for (size_t i = 0; i < p.size(); ++i)
      if (!p.frozen[i] && std::find(scene.particles.frozen_types.begin(), scene.particles.frozen_types.end(), p.type[i]) ==
                              scene.particles.frozen_types.end()) {
        info.grain_diameter = 2 * p.radius[i];
        info.grain_density = p.mass[i] / (dim == 3 ? M_PI / 6 * std::pow(info.grain_diameter, 3) : M_PI / 4 * std::pow(info.grain_diameter, 2));
        break;
      }
  }
  info.pile_H = row.moving * std::pow(info.grain_diameter, dim - 1) / area;

  const ProfileSettings& ps = scene.profiles;
  std::unique_ptr<ProfileSampler<ExecSpace>> sampler;
  ProfileMeta meta;
  if (ps.enabled()) {
    ProfileGridShape shape;
    shape.dim = dim;
    shape.bin_width = ps.bin_width;
    shape.z_lo = floor - 2.0 * info.grain_diameter;
    const double top = floor + (ps.z_max > 0 ? ps.z_max : 2.5 * info.pile_H + 5.0 * info.grain_diameter);
    shape.n_bins = std::max(1, static_cast<int>(std::ceil((top - shape.z_lo) / ps.bin_width)));
    shape.gaussian = ps.method == ProfileSettings::Method::Gaussian;
    shape.width = ps.gaussian_width;
    sampler = std::make_unique<ProfileSampler<ExecSpace>>(ps, shape, area);
    meta.grid = shape;
    meta.sample_every = ps.sample_every;
    meta.window = ps.window;
    meta.stress = ps.stress;
  }
  std::vector<ProfileWindow> windows;
  TimeSeries series;
  MsdReference<M> msd;
  const double length_y = dim == 3 && box.periodic[1] ? box.length(1) : 0.0;
  RunFile run_file(out.string());

  const std::string thermo_path = (out / "thermo.csv").string();
  std::unique_ptr<AtomicFile> thermo = root ? std::make_unique<AtomicFile>(thermo_path) : nullptr;
  std::vector<std::string> thermo_lines;  // kept for checkpoints: a restart rewrites thermo.csv whole
  auto csv_line = [&](const std::string& line) {
    thermo_lines.push_back(line);
    if (thermo) std::fputs(line.c_str(), thermo->handle());
  };
  auto commit_thermo = [&] {
    if (thermo) thermo->commit();
  };
  RegimeMonitor monitor(scene.steady);
  TiltSchedule tilt(scene.tilt, first.theta_degrees);
  double max_overlap = 0;
  long overlap_warnings = 0;
  auto record = [&](const ThermoRow& r) {
    // overlap monitor: a warning the first time the scene's level is passed, and again each time
    // the deepest overlap seen doubles
    const double overlap = sim.max_overlap();
    if (overlap > sim.overlap_warning() && overlap > 2 * max_overlap) {
      ++overlap_warnings;
      if (root) std::fprintf(stderr, "%sbagnold: warning: step %ld: a contact overlaps by %.3g of the smaller diameter, above "
                   "run.overlap_warning = %g (dt = t_col/%.3g); forces that deep are outside the contact model\n",
                   options.progress && isatty(STDERR_FILENO) ? "\n" : "", r.step, overlap, sim.overlap_warning(),
                   sim.collision_time() / sim.dt());
    }
    max_overlap = std::max(max_overlap, overlap);
    const double per_grain = r.moving > 0 ? (r.ke_trans + r.ke_rot) / r.moving : 0.0;
    monitor.add({r.time, per_grain, r.mean_z - floor});
    const MsdSums mine = msd_sums(sim.state().space, sim.state().particles, length_y, msd);
    double sums[4] = {mine.y, mine.z, mine.yy, mine.zz};
    comm.sum_in_place(sums, 4);
    const MeanSquareDisplacement d = msd.grains > 0 ? MsdSums{sums[0], sums[1], sums[2], sums[3]}.of(msd.grains)
                                                    : MeanSquareDisplacement{std::nan(""), std::nan("")};
    const std::vector<double> values = {double(r.step), r.time, r.ke_trans, r.ke_rot, double(r.contacts), r.coordination(),
                                        r.theta_degrees, r.mean_z - floor, d.y, d.z};
    const auto columns = series.columns();
    for (size_t k = 0; k < values.size(); ++k) columns[k]->push_back(values[k]);
    char line[512];
    std::snprintf(line, sizeof line, "%ld,%.10g,%.12g,%.12g,%ld,%.10g,%.8g,%s,%.8g,%.8g,%.8g\n", r.step, r.time, r.ke_trans,
                  r.ke_rot, r.contacts, r.theta_degrees, r.mean_z - floor, regime_name(monitor.regime()), r.coordination(),
                  d.y, d.z);
    csv_line(line);
  };
  auto snapshot_of = [&]() {
    const HostParticles h = sim.to_host();
    Snapshot s;
    s.step = sim.step_count();
    s.time = sim.time();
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
  };
  auto write_run_file = [&](const Snapshot* snap) {
    if (root) run_file.write(info, series, sampler ? &meta : nullptr, windows, snap);
  };

  const bool live = options.progress && isatty(STDERR_FILENO);
  const long steps = scene.run.steps;
  const long n = sim.total_grains();
  const char* integrators[] = {"velocity-Verlet", "Gear predictor-corrector"};
  const char* precisions[] = {"double", "mixed", "float"};
  if (root)
    std::printf("bagnold: %s, %dD, %ld grains, up to %ld steps of dt = %g = t_col/%.4g (%s, %s precision, %s list) on %s (%d threads)"
                " x %d ranks (%s blocks of %.4g x %.4g d)\n",
                scene.name.c_str(), scene.dimension, n, steps, sim.dt(), sim.collision_time() / sim.dt(),
                integrators[static_cast<int>(scene.run.integrator)], precisions[static_cast<int>(scene.run.precision)],
                sim.state().list.half ? "half" : "full", backend,
                ExecSpace::concurrency(), comm.size(), decomposition.c_str(), box.length(0) / grid.ranks[0],
                box.length(1) / grid.ranks[1]);
  if (initial.built && root)
    std::printf("  base: %s, %ld grains, top at z = %.4g, centres spread over %.4g d, areal fraction %.4g, coverage %.4g\n",
                initial.base.kind.c_str(), initial.base.grains, initial.base.top, initial.base.thickness,
                initial.base.areal_fraction, initial.base.coverage);
  std::fflush(stdout);

  using StopWhen = SteadySettings::StopWhen;
  auto reached = [&] {
    const FlowRegime r = monitor.regime();
    switch (scene.steady.stop_when) {
      case StopWhen::Steady: return r == FlowRegime::Steady;
      case StopWhen::Stopped: return r == FlowRegime::NoFlow;
      case StopWhen::Settled: return r == FlowRegime::Steady || r == FlowRegime::NoFlow;
      default: return false;
    }
  };
  double stop_at = INFINITY;  // time at which the run ends on its own (stop_when + sample_time)
  std::string ended = "run.steps reached";
  long done = 0;
  bool settled = false;  // stop_when reached: the steady-state sampling starts

  auto start_sampling = [&] {
    if (!sampler || sampler->started()) return;
    sampler->start(sim.time());
    const double height = row.mean_z - floor;  // mean height of the moving grains: about half the pile's
    set_msd_reference(sim.state().space, sim.state().particles, length_y, sim.state().max_gid, floor + 0.5 * height,
                      floor + 1.5 * height, sim.time(), msd);
    share_msd_reference(comm, msd);
    series.msd_t0 = msd.t0, series.msd_z_lo = msd.z_lo, series.msd_z_hi = msd.z_hi, series.msd_grains = msd.grains;
  };
  auto write_checkpoint = [&](const char* name = "checkpoint.bin") {
    CheckpointWriter w;
    w.put_string("driver.scene", resolved_toml);
    w.put_value("driver.box", box);
    w.put_value("driver.floor", floor);
    w.put_string("driver.base_kind", initial.base.kind);
    w.put_value("driver.base", BaseNumbers::of(initial.base));
    w.put_value("driver.done", done);
    w.put_value("driver.stop_at", stop_at);
    w.put_value("driver.settled", settled);
    w.put_string("driver.ended", ended);
    w.put_strings("driver.thermo_lines", thermo_lines);
    w.put_value("driver.row", row);
    const std::vector<std::string> names = TimeSeries::names();
    const auto columns = series.columns();
    for (size_t k = 0; k < names.size(); ++k) w.put("series." + names[k], *columns[k]);
    w.put("series.msd", std::vector<double>{series.msd_t0, series.msd_z_lo, series.msd_z_hi, double(series.msd_grains)});
    w.put_value("driver.windows", static_cast<std::uint64_t>(windows.size()));
    for (size_t k = 0; k < windows.size(); ++k) save_window(w, k, windows[k]);
    monitor.save(w);
    tilt.save(w);
    if (sampler) sampler->save(w, comm);
    w.put_value("msd.grains", msd.grains);
    if (msd.grains > 0) {
      put_view(w, "msd.yz", msd.yz, static_cast<int>(msd.yz.extent(0)));
      put_view(w, "msd.bulk", msd.bulk, static_cast<int>(msd.bulk.extent(0)));
      w.put("msd.numbers", std::vector<double>{msd.t0, msd.z_lo, msd.z_hi});
    }
    sim.write_checkpoint(w);  // collective: every rank's grains reach the root's writer
    if (root) w.commit((out / name).string());
  };

  long first_step = 1;
  if (restart) {
    const CheckpointReader& r = *restart;
    done = r.get_value<long>("driver.done");
    first_step = done + 1;
    stop_at = r.get_value<double>("driver.stop_at");
    settled = r.get_value<bool>("driver.settled");
    ended = r.get_string("driver.ended");
    for (const std::string& line : r.get_strings("driver.thermo_lines")) csv_line(line);
    row = r.get_value<ThermoRow>("driver.row");
    const std::vector<std::string> names = TimeSeries::names();
    const auto columns = series.columns();
    for (size_t k = 0; k < names.size(); ++k) *columns[k] = r.get<double>("series." + names[k]);
    const std::vector<double> m = r.get<double>("series.msd");
    series.msd_t0 = m.at(0), series.msd_z_lo = m.at(1), series.msd_z_hi = m.at(2), series.msd_grains = static_cast<long>(m.at(3));
    const auto n_windows = r.get_value<std::uint64_t>("driver.windows");
    for (std::uint64_t k = 0; k < n_windows; ++k) windows.push_back(load_window(r, k));
    monitor.load(r);
    tilt.load(r);
    if (sampler) sampler->load(r, comm);
    msd.grains = r.get_value<long>("msd.grains");
    if (msd.grains > 0) {
      get_view(r, "msd.yz", msd.yz);
      get_view(r, "msd.bulk", msd.bulk);
      const std::vector<double> q = r.get<double>("msd.numbers");
      msd.t0 = q.at(0), msd.z_lo = q.at(1), msd.z_hi = q.at(2);
    }
    if (root) run_file.drop_snapshots_after(done);
    if (root) std::printf("  restarted from %s at step %ld (t = %.10g)\n", r.path().c_str(), done, sim.time());
  } else {
    csv_line("step,time,ke_trans,ke_rot,contacts,theta,height,regime,coordination,msd_y,msd_z\n");
    record(row);
    if (sampler && ps.start == ProfileSettings::Start::Time && sim.time() >= ps.start_time) start_sampling();
  }
  StopSignals signals;
  const auto start = std::chrono::steady_clock::now();
  memory::reset_peak();  // the peak of the time-stepping loop, with everything it starts from
  auto last_display = start;
  try {
    for (long k = first_step; k <= steps; ++k) {
      if (!scene.tilt.empty()) {
        const double theta = tilt.update(sim.time(), monitor);
        if (theta != sim.theta_degrees()) sim.set_theta(theta);
      }
      const bool sample = sampler && sampler->due(k);
      memory::begin_step();
      sim.step(sample ? sampler->stress_sink() : nullptr, /*leave_kick=*/true);
      memory::end_step();
      done = k;
      // The closing half-kick goes into the next step's drift pass unless something reads
      // velocities after this step.
      const bool thermo_step = k % scene.run.thermo_every == 0 || k == steps;
      const bool stop_due = sim.time() >= stop_at - 0.5 * sim.dt();  // (a thermo row may bring stop_at forward)
      const bool dump_step = scene.output.dump_every > 0 && k % scene.output.dump_every == 0;
      const bool snapshot_step = scene.output.snapshot_every > 0 && k % scene.output.snapshot_every == 0;
      const bool checkpoint_step = scene.output.checkpoint_every > 0 && k % scene.output.checkpoint_every == 0;
      if (sample || thermo_step || stop_due || dump_step || snapshot_step || checkpoint_step || g_stop_signal != 0)
        sim.finish_kick();
      if (sample) {
        sim.sampling([&] { sampler->sample(sim.state()); });
        if (sampler->window_full(sim.time(), sim.dt())) {
          windows.push_back(sampler->finish_window(sim.time(), sim.theta_degrees(), dim, comm));
          sim.sampling([&] { write_run_file(nullptr); });
        }
      }
      if (thermo_step) {
        row = sim.thermo();
        record(row);
        if (!settled && tilt.finished() && reached()) {
          settled = true;
          stop_at = sim.time() + scene.steady.sample_time;
          ended = std::string("stop_when: ") + regime_name(monitor.regime()) + " at t = " + number_text(sim.time()) +
                  ", then sample_time = " + number_text(scene.steady.sample_time);
          if (ps.start == ProfileSettings::Start::Steady) start_sampling();
        }
        if (sampler && ps.start == ProfileSettings::Start::Time && sim.time() >= ps.start_time - 0.5 * sim.dt())
          start_sampling();
      }
      if (dump_step) {
        const HostParticles all = sim.to_host();
        if (root) write_lammps_dump((out / ("dump." + std::to_string(k) + ".txt")).string(), k, all);
      }
      if (snapshot_step) {
        const Snapshot snap = snapshot_of();
        sim.sampling([&] { write_run_file(&snap); });
      }
      if (checkpoint_step) {
        write_run_file(nullptr);
        write_checkpoint();
      }
      const bool stop = sim.time() >= stop_at - 0.5 * sim.dt();
      const auto now = std::chrono::steady_clock::now();
      if (live && root && (std::chrono::duration<double>(now - last_display).count() > 0.25 || k == steps || stop)) {
        last_display = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double rate = (k - first_step + 1) / elapsed;
        std::fprintf(stderr, "\r  step %ld/%ld  t = %.4g  theta = %.3g  %.0f steps/s  ETA %s  KE = %.6g  %s   ", k, steps,
                     sim.time(), sim.theta_degrees(), rate, format_duration((steps - k) / rate).c_str(), row.ke_trans,
                     regime_name(monitor.regime()));
        std::fflush(stderr);
      }
      if (stop) {
        if (!thermo_step) {
          row = sim.thermo();
          record(row);
        }
        break;
      }
      // mpirun passes a signal to every rank, not necessarily at the same step: they agree at the
      // next thermo row (one more global synchronisation per step would slow every step)
      const int signal = comm.size() == 1 ? g_stop_signal
                         : thermo_step   ? static_cast<int>(comm.max(static_cast<long>(g_stop_signal)))
                                         : 0;
      if (signal != 0) {
        // a checkpoint at a step boundary; thermo.csv and run.h5 as they stand; no summary.txt
        write_run_file(nullptr);
        write_checkpoint();
        commit_thermo();
        if (live && root) std::fprintf(stderr, "\n");
        const char* name = signal == SIGINT ? "SIGINT" : "SIGTERM";
        if (root) std::fprintf(stderr, "bagnold: %s at step %ld: checkpoint written to %s; continue with: bagnold run --restart %s\n",
                     name, k, (out / "checkpoint.bin").c_str(), out.c_str());
        return 128 + signal;
      }
    }
  } catch (const NumericalError& e) {
    commit_thermo();  // keep the rows up to the failure: they show how it went wrong
    if (scene.output.checkpoint_every > 0) {
      // the failing state, for inspection; checkpoint.bin still holds the last good one
      write_checkpoint("emergency-checkpoint.bin");
      throw NumericalError(std::string(e.what()) + "\n  the failing state is in " + (out / "emergency-checkpoint.bin").string() +
                           "; the last good checkpoint (if one was due) is " + (out / "checkpoint.bin").string());
    }
    throw;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (live && root) std::fprintf(stderr, "\n");
  commit_thermo();
  if (scene.output.dump_final) {
    const HostParticles final_state = sim.to_host();
    if (root) write_lammps_dump((out / "final.dump").string(), sim.step_count(), final_state);
    if (root) write_lammps_data((out / "final.data").string(), "bagnold " + scene.name + " at step " + std::to_string(sim.step_count()) +
                      ", t = " + number_text(sim.time()), final_state);
  }
  write_run_file(nullptr);
  if (scene.output.checkpoint_every > 0) write_checkpoint();
  const long steps_here = done - first_step + 1;

  char buf[512];
  std::string summary;
  std::snprintf(buf, sizeof buf, "scene: %s\nbackend: %s (%d threads)\ngrains: %ld\nsteps: %ld\nwall_seconds: %.3f\n",
                scene.path.c_str(), backend, ExecSpace::concurrency(), n, steps_here, wall);
  summary += buf;
  summary += "ranks: " + std::to_string(comm.size()) + "\ndecomposition: " + decomposition + "\n";
  {
    // the halo at the last rebuild, summed over ranks: what perf/mpi_scaling's model counts
    const HaloCounts& h = sim.state().halo.counts();
    long counts[4] = {h.ghosts_local, h.ghosts_remote, h.messages, h.migrated_total};
    comm.sum_in_place(counts, 4);
    summary += "ghosts_local: " + std::to_string(counts[0]) + "\nghosts_remote: " + std::to_string(counts[1]) +
               "\nhalo_messages_per_step: " + std::to_string(counts[2]) + "\nhalo_bytes_per_step: " +
               std::to_string(counts[1] * kGhostMoving * 8) + "\nmigrated_grains: " + std::to_string(counts[3]) + "\n";
  }
  // the phase timers below are the root rank's
  std::snprintf(buf, sizeof buf, "steps_per_second: %.1f\natom_steps_per_second: %.4g\nneighbor_builds: %d\nskin_check: %s\n",
                steps_here / wall, double(steps_here) * n / wall, sim.neighbor_builds(),
                scene.run.rebuild_every > 0 ? "none (rebuild_every)"
                : scene.run.skin_check == SkinCheck::MeanFlow ? "mean_flow" : "displacement");
  summary += buf;
  {
    // Kokkos allocations (src/MemoryTracker.hpp) and list slots, summed over ranks
    long totals[2] = {static_cast<long>(memory::peak_bytes()), static_cast<long>(sim.state().list.n_slots)};
    comm.sum_in_place(totals, 2);
    std::snprintf(buf, sizeof buf, "neighbor_list: %s\nneighbor_slots_per_grain: %.3f\n", sim.state().list.half ? "half" : "full",
                  double(totals[1]) / n);
    summary += buf;
    if (memory::tracking()) {
      std::snprintf(buf, sizeof buf, "memory_peak_bytes: %ld\nmemory_bytes_per_grain: %.1f\n", totals[0], double(totals[0]) / n);
      summary += buf;
      std::string labels;  // this rank's
      for (const auto& [label, bytes] : memory::peak_by_label())
        labels += (labels.empty() ? "" : ", ") + label + " " + std::to_string(bytes);
      summary += "memory_at_peak: " + labels + "\n";
      long copies[2] = {static_cast<long>(memory::step_copies()), static_cast<long>(memory::step_copy_bytes())};
      comm.sum_in_place(copies, 2);
      std::snprintf(buf, sizeof buf, "host_device_copies: %ld\nhost_device_bytes: %ld\n", copies[0], copies[1]);
      summary += buf;
    }
  }
  for (int p = 0; p < static_cast<int>(Phase::Count); ++p) {
    std::snprintf(buf, sizeof buf, "seconds_%s: %.3f\n", phase_name(static_cast<Phase>(p)), sim.timers().seconds[p]);
    summary += buf;
  }
  if (comm.size() > 1) {  // the same phases on the slowest rank: the others wait for it at the next message
    for (int p = 0; p < static_cast<int>(Phase::Count); ++p) {
      std::snprintf(buf, sizeof buf, "slowest_rank_seconds_%s: %.3f\n", phase_name(static_cast<Phase>(p)),
                    comm.max(sim.timers().seconds[p]));
      summary += buf;
    }
  }
  std::snprintf(buf, sizeof buf, "final_ke_trans: %.12g\nfinal_ke_rot: %.12g\nfinal_contacts: %ld\n", row.ke_trans,
                row.ke_rot, row.contacts);
  summary += buf;
  summary += "dimension: " + std::to_string(scene.dimension) + "\nmoving_grains: " + std::to_string(row.moving) + "\n";
  if (initial.built) {
    const double area = scene.dimension == 3 ? scene.pile.length * scene.pile.width : scene.pile.length;
    summary += "pile_H: " + number_text(row.moving * std::pow(scene.pile.diameter, scene.dimension - 1) / area) + "\n";
    summary += "base_kind: " + initial.base.kind + "\nbase_grains: " + std::to_string(initial.base.grains) +
               "\nbase_top: " + number_text(initial.base.top) + "\nbase_thickness: " + number_text(initial.base.thickness) +
               "\nbase_areal_fraction: " + number_text(initial.base.areal_fraction) +
               "\nbase_coverage: " + number_text(initial.base.coverage) +
               "\nbase_settle_steps: " + std::to_string(initial.base.settle_steps) + "\n";
  }
  std::snprintf(buf, sizeof buf, "dt: %.10g\nsteps_per_collision: %.6g\nmax_overlap: %.6g\noverlap_warnings: %ld\n", sim.dt(),
                sim.collision_time() / sim.dt(), max_overlap, overlap_warnings);
  summary += buf;
  summary += "profile_windows: " + std::to_string(windows.size()) + "\n";
  summary += "steps_done: " + std::to_string(done) + "\nfinal_time: " + number_text(sim.time()) + "\nended: " + ended + "\n";
  summary += "final_theta: " + number_text(sim.theta_degrees()) + "\nfinal_height: " + number_text(row.mean_z - floor) + "\n";
  summary += std::string("regime: ") + regime_name(monitor.regime()) + "\nregime_reason: " + monitor.reason() + "\n";
  summary += "steady_time: " + number_text(monitor.steady_since()) + "\n";
  summary += "theta_stop: " + number_text(tilt.theta_stop()) + "\ntheta_flow: " + number_text(tilt.theta_flow()) + "\n";
  for (const TiltSegment& g : scene.tilt)
    if (g.kind == TiltSegment::Kind::Scan) {
      summary += "scan_step: " + number_text(g.step) + "\n";  // theta_flow - theta_stop > step: hysteresis
      break;
    }
  for (const std::string& e : tilt.events()) summary += "tilt_event: " + e + "\n";
  if (!root) return 0;
  write_text((out / "summary.txt").string(), summary);
  std::printf("%s", summary.c_str());
  std::printf("results in %s/ (thermo.csv, run.h5, run.xmf, summary.txt, config.resolved.toml%s%s)\n", out.string().c_str(),
              scene.output.dump_final ? ", final.dump, final.data" : "", scene.output.checkpoint_every > 0 ? ", checkpoint.bin" : "");
  if (sampler) std::printf("profile windows: %zu (bagnold analyze %s)\n", windows.size(), out.string().c_str());
  return 0;
}

}  // namespace

int run_scene(const RunOptions& options) {
  try {
    Scene scene = load_scene(options.scene_path, options.overrides);
    if (options.steps >= 0) scene.run.steps = options.steps;
    if (!options.out_dir.empty()) scene.output.dir = options.out_dir;
    if (options.thermo_every > 0) scene.run.thermo_every = options.thermo_every;
    if (options.position_jitter >= 0) scene.particles.position_jitter = options.position_jitter;
    const std::string& b = options.backend;
#ifdef KOKKOS_ENABLE_CUDA
    if (b == "cuda" || b == "default") return run_on<Kokkos::Cuda>(scene, options, "Cuda");
#endif
#ifdef KOKKOS_ENABLE_OPENMP
    if (b == "openmp" || b == "default") return run_on<Kokkos::OpenMP>(scene, options, "OpenMP");
#endif
#ifdef KOKKOS_ENABLE_SERIAL
    if (b == "serial" || b == "default") return run_on<Kokkos::Serial>(scene, options, "Serial");
#endif
    std::cerr << "bagnold: backend '" << b << "' is not enabled in this build\n";
    return 2;
  } catch (const SceneError& e) {  // these three are the same on every rank: the root says it once
    if (options.comm.is_root()) std::cerr << "bagnold: error: " << e.what() << "\n";
    return 2;
  } catch (const NumericalError& e) {
    if (options.comm.is_root()) std::cerr << "\nbagnold: numerical failure: " << e.what() << "\n";
    return 3;
  } catch (const CheckpointError& e) {
    if (options.comm.is_root()) std::cerr << "bagnold: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "\nbagnold: " << (options.comm.size() > 1 ? "rank " + std::to_string(options.comm.rank()) + ": " : "")
              << e.what() << "\n";
    return 1;
  }
}

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::HalfKick: return "half_kick";
    case Phase::Drift: return "drift";
    case Phase::Predict: return "predict";
    case Phase::Correct: return "correct";
    case Phase::Ghosts: return "ghosts";
    case Phase::Neighbors: return "neighbors";
    case Phase::Forces: return "forces";
    case Phase::Sampling: return "sampling";
    case Phase::KickKickDrift: return "kick_kick_drift";
    default: return "?";
  }
}

}  // namespace bagnold
