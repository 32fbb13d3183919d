// Runs the installed default scene for a few steps through bagnold's library API:
//   consumer OUT_DIR
#include <Kokkos_Core.hpp>
#include <cstdio>

#include "base/Version.hpp"
#include "run/Driver.hpp"
#include "scene/Scene.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer OUT_DIR\n");
    return 2;
  }
  Kokkos::ScopeGuard kokkos(argc, argv);
  bagnold::RunOptions options;
  options.scene_path = BAGNOLD_DATA_DIR "/inputs/default.toml";
  const bagnold::Scene scene = bagnold::load_scene(options.scene_path);
  std::printf("%s: scene %s, %ld grains\n", bagnold::version_line().c_str(), scene.name.c_str(),
              scene.pile.count(scene.dimension));
  options.steps = 200;
  options.out_dir = argv[1];
  options.progress = false;
  return bagnold::run_scene(options);
}
