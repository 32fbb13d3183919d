#include "run/BackendChoice.hpp"

#include <filesystem>
#include <sstream>

#include "base/TextLines.hpp"
#include "io/Checkpoint.hpp"

namespace bagnold {

namespace {

long grains_in_checkpoint(const std::string& path) { return CheckpointReader(path).get_value<long>("sim.grains"); }

long atoms_in_lammps_header(const std::string& path) {
  TextLines in(path);
  std::string line;
  while (in.next(line)) {
    std::istringstream words(line);
    long n = 0;
    std::string what;
    if (words >> n >> what && what == "atoms") return n;
  }
  return 0;
}

}  // namespace

long grains_at_start(const Scene& scene, const std::string& restart_dir) {
  if (!restart_dir.empty())
    return grains_in_checkpoint((std::filesystem::path(restart_dir) / "checkpoint.bin").string());
  if (!scene.particles.warm_start.empty()) return grains_in_checkpoint(scene.particles.warm_start);
  if (!scene.particles.lammps_data.empty()) return atoms_in_lammps_header(scene.particles.lammps_data);
  return scene.pile.count(scene.dimension);
}

}  // namespace bagnold
