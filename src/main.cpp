// bagnold command line: `bagnold run [SCENE] [--steps N] [--out DIR] [--backend B] [--no-progress]`.
#include <CLI/CLI.hpp>
#include <Kokkos_Core.hpp>

#include "Driver.hpp"

#ifndef BAGNOLD_DEFAULT_SCENE
#define BAGNOLD_DEFAULT_SCENE "inputs/default.toml"
#endif

int main(int argc, char** argv) {
  CLI::App app{"bagnold: discrete-element simulation of dense granular chute flow (Silbert et al. 2001)"};
  app.require_subcommand(1);
  bagnold::RunOptions options;
  options.scene_path = BAGNOLD_DEFAULT_SCENE;
  CLI::App* run = app.add_subcommand("run", "run a scene (default: the built-in default scene)");
  run->add_option("scene", options.scene_path, "scene file (TOML)")->capture_default_str();
  run->add_option("--steps", options.steps, "number of steps (overrides run.steps)")->check(CLI::NonNegativeNumber);
  run->add_option("--out", options.out_dir, "output folder (overrides output.dir)");
  run->add_option("--backend", options.backend, "serial, openmp, cuda or default")
      ->check(CLI::IsMember({"default", "serial", "openmp", "cuda"}));
  int threads = -1;
  run->add_option("--threads", threads, "host threads (default: OMP_NUM_THREADS or all cores)")->check(CLI::PositiveNumber);
  bool quiet = false;
  run->add_flag("--no-progress", quiet, "no live progress line");
  app.allow_extras(false);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  options.progress = !quiet;
  Kokkos::InitArguments kokkos_args;
  kokkos_args.num_threads = threads;
  Kokkos::ScopeGuard kokkos(kokkos_args);
  return bagnold::run_scene(options);
}
