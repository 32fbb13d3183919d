#include "Driver.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "AtomicFile.hpp"
#include "InitialState.hpp"
#include "Simulation.hpp"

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

template <class ExecSpace>
int run_on(const Scene& scene, const HostParticles& initial, const RunOptions& options, const char* backend) {
  Simulation<ExecSpace> sim(scene, initial);  // validates; throws before anything is written

  const std::filesystem::path out = scene.output.dir;
  std::filesystem::create_directories(out);
  write_text((out / "config.resolved.toml").string(), scene.resolved_toml());

  const std::string thermo_path = (out / "thermo.csv").string();
  AtomicFile thermo(thermo_path);
  std::FILE* csv = thermo.handle();
  std::fprintf(csv, "step,time,ke_trans,ke_rot,contacts,theta\n");
  auto write_row = [&](const ThermoRow& r) {
    std::fprintf(csv, "%ld,%.10g,%.12g,%.12g,%ld,%.10g\n", r.step, r.time, r.ke_trans, r.ke_rot, r.contacts, r.theta_degrees);
  };
  const bool live = options.progress && isatty(STDERR_FILENO);
  const long steps = scene.run.steps;
  const int n = sim.n_owned();
  std::printf("bagnold: %s, %d grains, %ld steps of dt = %g on %s (%d threads)\n", scene.name.c_str(), n, steps,
              scene.run.dt, backend, ExecSpace::concurrency());
  std::fflush(stdout);

  ThermoRow row = sim.thermo();
  write_row(row);
  const auto start = std::chrono::steady_clock::now();
  auto last_display = start;
  try {
    for (long k = 1; k <= steps; ++k) {
      sim.step();
      const bool thermo_step = k % scene.run.thermo_every == 0 || k == steps;
      if (thermo_step) {
        row = sim.thermo();
        write_row(row);
      }
      if (scene.output.dump_every > 0 && k % scene.output.dump_every == 0)
        write_lammps_dump((out / ("dump." + std::to_string(k) + ".txt")).string(), k, sim.to_host());
      const auto now = std::chrono::steady_clock::now();
      if (live && (std::chrono::duration<double>(now - last_display).count() > 0.25 || k == steps)) {
        last_display = now;
        const double elapsed = std::chrono::duration<double>(now - start).count();
        const double rate = k / elapsed;
        std::fprintf(stderr, "\r  step %ld/%ld  t = %.4g  %.0f steps/s  ETA %s  KE = %.6g   ", k, steps, sim.time(), rate,
                     format_duration((steps - k) / rate).c_str(), row.ke_trans);
        std::fflush(stderr);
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
                scene.path.c_str(), backend, ExecSpace::concurrency(), n, steps, wall);
  summary += buf;
  std::snprintf(buf, sizeof buf, "steps_per_second: %.1f\natom_steps_per_second: %.4g\nneighbor_builds: %d\n",
                steps / wall, double(steps) * n / wall, sim.neighbor_builds());
  summary += buf;
  for (int p = 0; p < static_cast<int>(Phase::Count); ++p) {
    std::snprintf(buf, sizeof buf, "seconds_%s: %.3f\n", phase_name(static_cast<Phase>(p)), sim.timers().seconds[p]);
    summary += buf;
  }
  std::snprintf(buf, sizeof buf, "final_ke_trans: %.12g\nfinal_ke_rot: %.12g\nfinal_contacts: %ld\n", row.ke_trans,
                row.ke_rot, row.contacts);
  summary += buf;
  write_text((out / "summary.txt").string(), summary);
  std::printf("%s", summary.c_str());
  std::printf("results in %s/ (thermo.csv, summary.txt, config.resolved.toml%s)\n", out.string().c_str(),
              scene.output.dump_final ? ", final.dump" : "");
  return 0;
}

}  // namespace

int run_scene(const RunOptions& options) {
  try {
    Scene scene = load_scene(options.scene_path);
    if (options.steps >= 0) scene.run.steps = options.steps;
    if (!options.out_dir.empty()) scene.output.dir = options.out_dir;
    if (options.thermo_every > 0) scene.run.thermo_every = options.thermo_every;
    if (options.position_jitter >= 0) scene.particles.position_jitter = options.position_jitter;
    const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
    const std::string& b = options.backend;
#ifdef KOKKOS_ENABLE_CUDA
    if (b == "cuda" || b == "default") return run_on<Kokkos::Cuda>(scene, initial, options, "Cuda");
#endif
#ifdef KOKKOS_ENABLE_OPENMP
    if (b == "openmp" || b == "default") return run_on<Kokkos::OpenMP>(scene, initial, options, "OpenMP");
#endif
#ifdef KOKKOS_ENABLE_SERIAL
    if (b == "serial" || b == "default") return run_on<Kokkos::Serial>(scene, initial, options, "Serial");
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
