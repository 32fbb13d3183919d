#include "Driver.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "AtomicFile.hpp"
#include "BuildInitialState.hpp"
#include "FlowRegime.hpp"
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

template <class ExecSpace>
int run_on(const Scene& scene, const RunOptions& options, const char* backend) {
  const InitialState initial = build_initial_state<ExecSpace>(scene);  // a random-packing base settles first
  Scene first = scene;  // the first segment of a tilt history sets the starting angle
  if (!scene.tilt.empty()) {
    const TiltSegment& g = scene.tilt.front();
    const double start = g.kind == TiltSegment::Kind::Ramp ? g.from : g.theta;
    if (std::isfinite(start)) first.theta_degrees = start;
  }
  Simulation<ExecSpace> sim(first, initial.particles);  // validates; throws before anything is written
  const double floor = initial.built ? initial.base.top : base_top(initial.particles, scene.particles.frozen_types);

  const std::filesystem::path out = scene.output.dir;
  std::filesystem::create_directories(out);
  std::filesystem::remove(out / "summary.txt");  // a folder holds a finished run only when summary.txt is there
  write_text((out / "config.resolved.toml").string(), scene.resolved_toml());

  const std::string thermo_path = (out / "thermo.csv").string();
  AtomicFile thermo(thermo_path);
  std::FILE* csv = thermo.handle();
  std::fprintf(csv, "step,time,ke_trans,ke_rot,contacts,theta,height,regime\n");
  RegimeMonitor monitor(scene.steady);
  TiltSchedule tilt(scene.tilt, first.theta_degrees);
  auto record = [&](const ThermoRow& r) {
    const double per_grain = r.moving > 0 ? (r.ke_trans + r.ke_rot) / r.moving : 0.0;
    monitor.add({r.time, per_grain, r.mean_z - floor});
    std::fprintf(csv, "%ld,%.10g,%.12g,%.12g,%ld,%.10g,%.8g,%s\n", r.step, r.time, r.ke_trans, r.ke_rot, r.contacts,
                 r.theta_degrees, r.mean_z - floor, regime_name(monitor.regime()));
  };
  const bool live = options.progress && isatty(STDERR_FILENO);
  const long steps = scene.run.steps;
  const int n = sim.n_owned();
  std::printf("bagnold: %s, %dD, %d grains, up to %ld steps of dt = %g on %s (%d threads)\n", scene.name.c_str(),
              scene.dimension, n, steps, scene.run.dt, backend, ExecSpace::concurrency());
  if (initial.built)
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

  ThermoRow row = sim.thermo();
  record(row);
  const auto start = std::chrono::steady_clock::now();
  auto last_display = start;
  long done = 0;
  try {
    for (long k = 1; k <= steps; ++k) {
      if (!scene.tilt.empty()) {
        const double theta = tilt.update(sim.time(), monitor);
        if (theta != sim.theta_degrees()) sim.set_theta(theta);
      }
      sim.step();
      done = k;
      const bool thermo_step = k % scene.run.thermo_every == 0 || k == steps;
      if (thermo_step) {
        row = sim.thermo();
        record(row);
        if (!std::isfinite(stop_at) && tilt.finished() && reached()) {
          stop_at = sim.time() + scene.steady.sample_time;
          ended = std::string("stop_when: ") + regime_name(monitor.regime()) + " at t = " + number_text(sim.time()) +
                  ", then sample_time = " + number_text(scene.steady.sample_time);
        }
      }
      if (scene.output.dump_every > 0 && k % scene.output.dump_every == 0)
        write_lammps_dump((out / ("dump." + std::to_string(k) + ".txt")).string(), k, sim.to_host());
      const bool stop = sim.time() >= stop_at - 0.5 * scene.run.dt;
      const auto now = std::chrono::steady_clock::now();
      if (live && (std::chrono::duration<double>(now - last_display).count() > 0.25 || k == steps || stop)) {
        last_display = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double rate = k / elapsed;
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
    }
  } catch (const NumericalError&) {
    thermo.commit();  // keep the rows up to the failure: they show how it went wrong
    throw;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (live) std::fprintf(stderr, "\n");
  thermo.commit();
  if (scene.output.dump_final) write_lammps_dump((out / "final.dump").string(), sim.step_count(), sim.to_host());

  char buf[512];
  std::string summary;
  std::snprintf(buf, sizeof buf, "scene: %s\nbackend: %s (%d threads)\ngrains: %d\nsteps: %ld\nwall_seconds: %.3f\n",
                scene.path.c_str(), backend, ExecSpace::concurrency(), n, done, wall);
  summary += buf;
  std::snprintf(buf, sizeof buf, "steps_per_second: %.1f\natom_steps_per_second: %.4g\nneighbor_builds: %d\n",
                done / wall, double(done) * n / wall, sim.neighbor_builds());
  summary += buf;
  for (int p = 0; p < static_cast<int>(Phase::Count); ++p) {
    std::snprintf(buf, sizeof buf, "seconds_%s: %.3f\n", phase_name(static_cast<Phase>(p)), sim.timers().seconds[p]);
    summary += buf;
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
  write_text((out / "summary.txt").string(), summary);
  std::printf("%s", summary.c_str());
  std::printf("results in %s/ (thermo.csv, summary.txt, config.resolved.toml%s)\n", out.string().c_str(),
              scene.output.dump_final ? ", final.dump" : "");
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
  } catch (const SceneError& e) {
    std::cerr << "bagnold: error: " << e.what() << "\n";
    return 2;
  } catch (const NumericalError& e) {
    std::cerr << "\nbagnold: numerical failure: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "\nbagnold: " << e.what() << "\n";
    return 1;
  }
}

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::HalfKick: return "half_kick";
    case Phase::Drift: return "drift";
    case Phase::Ghosts: return "ghosts";
    case Phase::Neighbors: return "neighbors";
    case Phase::Forces: return "forces";
    default: return "?";
  }
}

}  // namespace bagnold
