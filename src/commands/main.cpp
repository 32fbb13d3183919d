// bagnold command line: `bagnold run [SCENE] ...`, `bagnold sweep SCENE --vary KEY=v1,v2 --out DIR`,
// `bagnold analyze RUN_DIR ...`, `bagnold judge RUN_DIR` and `bagnold compare RUN_DIR ...`.
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include "base/Version.hpp"
#include "commands/AnalyzeCommand.hpp"
#include "base/Comm.hpp"
#include "commands/CompareCommand.hpp"
#include "commands/JudgeCommand.hpp"
#include "run/Driver.hpp"
#include "engine/MemoryTracker.hpp"
#include "commands/SweepCommand.hpp"

#ifndef BAGNOLD_SOURCE_DIR
#define BAGNOLD_SOURCE_DIR "."
#endif

namespace {

// A number above zero, or from zero on (with_zero), named in a few words when it is not (CLI11's
// own NonNegativeNumber and PositiveNumber print their bound as a 309-digit number).
CLI::Validator positive(bool with_zero) {
  const std::string bound = with_zero ? ">= 0" : "> 0";
  return CLI::Validator(
      [with_zero, bound](std::string& text) -> std::string {
        double v = 0;
        const bool ok = CLI::detail::lexical_cast(text, v) && (with_zero ? v >= 0 : v > 0);
        return ok ? "" : "must be a number " + bound + " (got " + text + ")";
      },
      "NUMBER " + bound, with_zero ? "at_least_zero" : "above_zero");
}
CLI::Validator at_least_zero() { return positive(true); }
CLI::Validator above_zero() { return positive(false); }

// Where the scenes and the LAMMPS reference data are: PREFIX/share/bagnold/{inputs,reference}
// beside an installed binary (PREFIX/bin/bagnold), else the source folder it was built from.
struct DataDirs {
  std::string inputs, reference;
};
DataDirs data_dirs() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path share = exe.parent_path().parent_path() / "share" / "bagnold";
    if (std::filesystem::is_regular_file(share / "inputs" / "default.toml", ec))
      return {(share / "inputs").string(), (share / "reference").string()};
  }
  return {BAGNOLD_SOURCE_DIR "/inputs", BAGNOLD_SOURCE_DIR "/tests/data"};
}

}  // namespace

namespace {

struct RunCommand {
  bagnold::RunOptions options;
  int threads = -1;
  bool quiet = false;
  CLI::App* app = nullptr;
};

void add_run(CLI::App& app, RunCommand& r) {
  bagnold::RunOptions& options = r.options;
  options.scene_path = data_dirs().inputs + "/default.toml";
  CLI::App* run = r.app = app.add_subcommand("run", "run a scene (default: the built-in default scene)");
  run->add_option("scene", options.scene_path, "scene file (TOML)")->capture_default_str();
  run->add_option("--steps", options.steps, "number of steps (overrides run.steps)")->check(at_least_zero());
  run->add_option("--out", options.out_dir, "output folder (overrides output.dir)");
  run->add_option("--thermo-every", options.thermo_every, "thermo.csv row interval (overrides run.thermo_every)")
      ->check(above_zero());
  run->add_option("--backend", options.backend,
                  "serial, openmp or cuda (default: cuda in a CUDA build; on the host, Serial for one thread or a "
                  "small pile, else OpenMP: summary.txt's backend_pick says why)")
      ->check(CLI::IsMember({"default", "serial", "openmp", "cuda"}));
  run->add_option("--threads", r.threads, "host threads (default: OMP_NUM_THREADS or all cores)")->check(above_zero());
  run->add_option("--set", options.overrides, "override a scene key: --set gravity.theta=22 (repeatable)")
      ->allow_extra_args(false);
  run->add_option("--restart", options.restart_dir,
                  "continue the run in this folder from its checkpoint.bin (scene: the folder's config.resolved.toml "
                  "unless given; only run.steps may differ)")
      ->check(CLI::ExistingDirectory);
  run->add_option("--from", options.from,
                  "warm start: take the grains, velocities and contact history of this run folder's checkpoint.bin (or "
                  "of a checkpoint file, such as inputs/states/*.ckpt.gz) instead of building them (sets "
                  "particles.warm_start)")
      ->check(CLI::ExistingPath);
  run->add_flag("--no-progress", r.quiet, "no live progress line");
  run->add_option("--position-jitter", options.position_jitter,
                  "shift every moving grain by a uniform random amount up to this (in d): chaos-floor runs")
      ->check(CLI::Range(0.0, 0.1));
}

CLI::App* add_compare(CLI::App& app, bagnold::CompareOptions& compare) {
  CLI::App* cmp = app.add_subcommand("compare", "compare a run with LAMMPS output or with another run");
  cmp->add_option("run", compare.run_dir, "bagnold output folder (thermo.csv, final.dump)")
      ->required()
      ->check(CLI::ExistingDirectory);
  const std::string ref = data_dirs().reference + "/lammps-bench-chute/";
  compare.lammps_log = ref + "log.chute.ref";
  compare.lammps_dump = ref + "dump.step1000.gz";
  cmp->add_option("--log", compare.lammps_log, "LAMMPS log with a thermo table")->capture_default_str();
  cmp->add_option("--dump", compare.lammps_dump, "LAMMPS dump at the last step")->capture_default_str();
  cmp->add_option("--against", compare.other_run, "another bagnold run folder instead of LAMMPS")
      ->check(CLI::ExistingDirectory);
  cmp->add_option("--steps", compare.steps, "comma-separated steps whose energies to compare")->capture_default_str();
  return cmp;
}

CLI::App* add_sweep(CLI::App& app, bagnold::SweepOptions& sweep) {
  CLI::App* swp = app.add_subcommand("sweep", "run a grid of scene-key values as independent cases (resumable)");
  swp->add_option("scene", sweep.scene_path, "scene file (TOML)")->required();
  // One KEY=v1,v2 per --vary, so that a scene path after it is not taken for another one.
  swp->add_option("--vary", sweep.vary,
                  "a key and its values: --vary gravity.theta=20,22,24 (repeatable; the grid is "
                  "their cartesian product)")
      ->required()
      ->allow_extra_args(false);
  swp->add_option("--out", sweep.out_dir, "sweep folder: cases/NAME/, cases.csv, phase-diagram.png")->required();
  swp->add_option("--jobs", sweep.jobs, "cases at once (default: cores / threads per case)")
      ->check(CLI::Range(1, 4096));
  swp->add_option("--threads-per-case", sweep.threads_per_case, "host threads of each case")
      ->check(CLI::Range(1, 4096))
      ->capture_default_str();
  swp->add_option("--steps", sweep.steps, "steps of each case (overrides run.steps)")->check(at_least_zero());
  swp->add_option("--chain", sweep.chain,
                  "warm-start each case from the checkpoint of its neighbour along this varied key (the case before "
                  "it in the key's order, the first from the scene): --chain gravity.theta");
  swp->add_flag("--dry-run", sweep.dry_run, "print the estimated cost of the sweep and run nothing");
  return swp;
}

CLI::App* add_analyze(CLI::App& app, bagnold::AnalyzeOptions& analyze, bool& no_plots) {
  CLI::App* ana = app.add_subcommand(
      "analyze", "profiles, stress and rheology of finished runs: summary.json, summary.md, PNG plots");
  ana->add_option("runs", analyze.run_dirs,
                  "run folders holding run.h5 (several: also the H^alpha and phi(theta) fits)")
      ->required()
      ->check(CLI::ExistingDirectory);
  ana->add_option("--out", analyze.out_dir,
                  "folder for the combined analysis of several runs (default: analysis-multi)");
  ana->add_option("--bulk-lo", analyze.bulk_lo,
                  "bottom of the bulk region, in d above the base (default: from the profiles)");
  ana->add_option("--bulk-hi", analyze.bulk_hi,
                  "top of the bulk region, in d above the base (default: from the profiles)");
  ana->add_option("--t-min", analyze.t_min, "leave out profile windows starting before this time");
  ana->add_option("--phi-max", analyze.phi_max,
                  "phi(theta) extrapolation target (default: the paper's 0.590 in 3D, 0.815 in 2D)");
  ana->add_option("--theta-r", analyze.theta_r, "report the fitted phi at this angle of repose");
  ana->add_flag("--no-plots", no_plots, "write the plot data and gnuplot scripts but no PNGs");
  return ana;
}

// `bagnold judge`: the [steady] settings on the command line, as optional overrides of the run's.
struct JudgeCommand {
  bagnold::JudgeOptions options;
  double window = 0, tolerance = 0, significance = 0, stopped_ke = 0, liftoff_rise = 0;
  int blocks = 0, unstable_windows = 0;
  std::string scene;
  CLI::App* app = nullptr;
};

void add_judge(CLI::App& app, JudgeCommand& j) {
  CLI::App* jdg = j.app =
      app.add_subcommand("judge", "judge a run's flow regime again from its thermo.csv (docs/regimes.md)");
  jdg->add_option("run", j.options.run_dir,
                  "run folder (thermo.csv, config.resolved.toml, summary.txt), or a thermo CSV")
      ->required()
      ->check(CLI::ExistingPath);
  jdg->add_option("--scene", j.scene, "scene whose [steady] settings to start from (default: the run's)")
      ->check(CLI::ExistingFile);
  jdg->add_option("--summary", j.options.summary, "summary.txt to read moving_grains from (default: the run's)")
      ->check(CLI::ExistingFile);
  jdg->add_option("--window", j.window, "steady.window")->check(above_zero());
  jdg->add_option("--blocks", j.blocks, "steady.blocks")->check(CLI::Range(3, 1000));
  jdg->add_option("--significance", j.significance, "steady.significance")->check(above_zero());
  jdg->add_option("--tolerance", j.tolerance, "steady.tolerance")->check(above_zero());
  jdg->add_option("--stopped-ke", j.stopped_ke, "steady.stopped_ke")->check(above_zero());
  jdg->add_option("--unstable-windows", j.unstable_windows, "steady.unstable_windows")->check(CLI::Range(1, 1000));
  jdg->add_option("--liftoff-rise", j.liftoff_rise, "steady.liftoff_rise")->check(above_zero());
  jdg->add_option("--grains", j.options.grains, "moving grains (default: summary.txt's moving_grains)")
      ->check(above_zero());
  jdg->add_flag("--timeline", j.options.timeline, "print every change of regime");
}

int judge(JudgeCommand& j) {
  bagnold::SteadySettings& s = j.options.steady;
  try {
    s = bagnold::run_steady_settings(j.options.run_dir, j.scene);
  } catch (const bagnold::SceneError& e) {
    std::fprintf(stderr, "bagnold judge: %s\n", e.what());
    return 2;
  }
  std::string& note = j.options.overrides_note;
  auto take = [&](const char* flag, auto value, auto& field) {
    if (!j.app->count(flag)) return;
    field = value;
    note += std::string(note.empty() ? " (" : ", ") + (flag + 2) + " from the command line";
  };
  take("--window", j.window, s.window);
  take("--blocks", j.blocks, s.blocks);
  take("--significance", j.significance, s.significance);
  take("--tolerance", j.tolerance, s.tolerance);
  take("--stopped-ke", j.stopped_ke, s.stopped_ke);
  take("--unstable-windows", j.unstable_windows, s.unstable_windows);
  take("--liftoff-rise", j.liftoff_rise, s.liftoff_rise);
  if (!note.empty()) note += ")";
  return bagnold::judge_command(j.options);
}

}  // namespace

int main(int argc, char** argv) {
#ifdef __GLIBC__
  // Freed host memory stays in the heap: every neighbor rebuild frees its scratch and allocates it
  // afresh (peak memory, ARCHITECTURE.md), and glibc would otherwise give blocks this large back
  // to the kernel and take a page fault per page to get them again (a quarter of the neighbor
  // phase on the benchmark, perf/README.md). Blocks over 32 MiB are still mapped on their own.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, INT_MAX);
#endif
  CLI::App app{"bagnold: discrete-element simulation of dense granular chute flow (Silbert et al. 2001)"};
  app.set_version_flag("--version", bagnold::version_line());
  app.require_subcommand(1);
  RunCommand run;
  add_run(app, run);
  bagnold::CompareOptions compare;
  CLI::App* cmp = add_compare(app, compare);
  bagnold::SweepOptions sweep;
  CLI::App* swp = add_sweep(app, sweep);
  bagnold::AnalyzeOptions analyze;
  bool no_plots = false;
  CLI::App* ana = add_analyze(app, analyze, no_plots);
  JudgeCommand judge_options;
  add_judge(app, judge_options);
  app.allow_extras(false);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;  // every usage error is exit code 2
  }
  if (*cmp) return bagnold::compare_command(compare);
  if (*ana) {
    analyze.plots = !no_plots;
    return bagnold::analyze_command(analyze);
  }
  if (*judge_options.app) return judge(judge_options);
  if (*swp) return bagnold::sweep_command(sweep, argv[0]);  // the parent never starts Kokkos: its cases do
  bagnold::RunOptions& options = run.options;
  options.progress = !run.quiet;
  options.threads_named = run.threads > 0 || std::getenv("OMP_NUM_THREADS") != nullptr;
  if (!options.restart_dir.empty() && run.app->count("scene") == 0)
    options.scene_path = options.restart_dir + "/config.resolved.toml";
  // Threads stay unbound unless the user binds them (libgomp's own default); saying so up front
  // keeps Kokkos from printing its binding advice on every run.
  setenv("OMP_PROC_BIND", "false", 0);
  // under mpirun every rank runs the scene on its block; a plain start is one rank without MPI
  bagnold::MpiSession mpi(&argc, &argv);
  options.comm = mpi.comm();
  if (!mpi.comm().is_root()) options.progress = false;
  Kokkos::InitArguments kokkos_args;
  kokkos_args.num_threads = run.threads;
  Kokkos::ScopeGuard kokkos(kokkos_args);
  bagnold::memory::start_tracking();  // summary.txt's memory per grain
  return bagnold::run_scene(options);
}
