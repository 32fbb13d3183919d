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

BackendChoice choose_host_backend(const Scene& scene, const std::string& restart_dir, bool backend_named,
                                  bool threads_named, int threads, int ranks) {
  if (threads == 1)
    return {true, std::string(backend_named ? "OpenMP asked with " : "") +
                      "one thread: Serial, the same kernels without a parallel region around each"};
  if (backend_named || threads_named) return {};
  const long per_rank = grains_at_start(scene, restart_dir) / ranks;
  if (per_rank < kThreadsPayFromGrains)
    return {true, "about " + std::to_string(per_rank) + " grains per rank, below " +
                      std::to_string(kThreadsPayFromGrains) + ", where " + std::to_string(threads) +
                      " threads save less than their parallel regions cost: Serial (perf/results/size_scan.md)"};
  return {false, "about " + std::to_string(per_rank) + " grains per rank, at least " +
                     std::to_string(kThreadsPayFromGrains) + ": OpenMP on " + std::to_string(threads) + " threads"};
}

}  // namespace bagnold
