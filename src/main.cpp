// bagnold command line: `bagnold run [SCENE] ...` and `bagnold compare RUN_DIR ...`.
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>
#include <cstdlib>

#include "CompareCommand.hpp"
#include "Driver.hpp"

#ifndef BAGNOLD_SOURCE_DIR
#define BAGNOLD_SOURCE_DIR "."
#endif
#define BAGNOLD_DEFAULT_SCENE BAGNOLD_SOURCE_DIR "/inputs/default.toml"

int main(int argc, char** argv) {
  CLI::App app{"bagnold: discrete-element simulation of dense granular chute flow (Silbert et al. 2001)"};
  app.require_subcommand(1);
  bagnold::RunOptions options;
  options.scene_path = BAGNOLD_DEFAULT_SCENE;
  CLI::App* run = app.add_subcommand("run", "run a scene (default: the built-in default scene)");
  run->add_option("scene", options.scene_path, "scene file (TOML)")->capture_default_str();
  run->add_option("--steps", options.steps, "number of steps (overrides run.steps)")->check(CLI::NonNegativeNumber);
  run->add_option("--out", options.out_dir, "output folder (overrides output.dir)");
  run->add_option("--thermo-every", options.thermo_every, "thermo.csv row interval (overrides run.thermo_every)")
      ->check(CLI::PositiveNumber);
  run->add_option("--backend", options.backend, "serial, openmp, cuda or default")
      ->check(CLI::IsMember({"default", "serial", "openmp", "cuda"}));
  int threads = -1;
  run->add_option("--threads", threads, "host threads (default: OMP_NUM_THREADS or all cores)")->check(CLI::PositiveNumber);
  bool quiet = false;
  run->add_flag("--no-progress", quiet, "no live progress line");
  run->add_option("--position-jitter", options.position_jitter,
                  "shift every moving grain by a uniform random amount up to this (in d): chaos-floor runs")
      ->check(CLI::Range(0.0, 0.1));

  bagnold::CompareOptions compare;
  CLI::App* cmp = app.add_subcommand("compare", "compare a run with LAMMPS output or with another run");
  cmp->add_option("run", compare.run_dir, "bagnold output folder (thermo.csv, final.dump)")->required()->check(CLI::ExistingDirectory);
  const std::string ref = std::string(BAGNOLD_SOURCE_DIR) + "/tests/data/lammps-bench-chute/";
  compare.lammps_log = ref + "log.chute.ref";
  compare.lammps_dump = ref + "dump.step1000.gz";
  cmp->add_option("--log", compare.lammps_log, "LAMMPS log with a thermo table")->capture_default_str();
  cmp->add_option("--dump", compare.lammps_dump, "LAMMPS dump at the last step")->capture_default_str();
  cmp->add_option("--against", compare.other_run, "another bagnold run folder instead of LAMMPS")->check(CLI::ExistingDirectory);
  cmp->add_option("--steps", compare.steps, "comma-separated steps whose energies to compare")->capture_default_str();
  app.allow_extras(false);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (*cmp) return bagnold::compare_command(compare);
  options.progress = !quiet;
  // Threads stay unbound unless the user binds them (libgomp's own default); saying so up front
  // keeps Kokkos from printing its binding advice on every run.
  setenv("OMP_PROC_BIND", "false", 0);
  Kokkos::InitArguments kokkos_args;
  kokkos_args.num_threads = threads;
  Kokkos::ScopeGuard kokkos(kokkos_args);
  return bagnold::run_scene(options);
}
