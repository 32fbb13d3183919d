#include "run/BackendChoice.hpp"

#include <filesystem>

#include "io/Checkpoint.hpp"
#include "io/LammpsData.hpp"

namespace bagnold {

namespace {

long grains_in_checkpoint(const std::string& path) { return CheckpointReader(path).get_value<long>("sim.grains"); }

}  // namespace

long grains_at_start(const Scene& scene, const std::string& restart_dir) {
  if (!restart_dir.empty())
    return grains_in_checkpoint((std::filesystem::path(restart_dir) / "checkpoint.bin").string());
  if (!scene.particles.warm_start.empty()) return grains_in_checkpoint(scene.particles.warm_start);
  if (!scene.particles.lammps_data.empty()) return lammps_data_atom_count(scene.particles.lammps_data);
  return scene.pile.count(scene.dimension);
}

}  // namespace bagnold
