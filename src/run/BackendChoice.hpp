#pragma once
// Which host backend a run takes when the user leaves it open. One thread runs on Serial: the
// same kernels, without the fork and join of an OpenMP parallel region around each of the step's
// launches, up to 45 % of a small pile's step. With no backend and no thread count named, a
// pile below kThreadsPayFromGrains also runs on Serial: there the threads save less than their
// regions cost (perf/results/size_scan.md measures where).
#include <string>

#include "scene/Scene.hpp"

namespace bagnold {

// Grains per rank from which OpenMP on all cores beats one Serial thread. On the 2-core machine
// of perf/results/size_scan.md, 2 threads cost about 20 us per step more than one in parallel
// regions and save about 11 ns per grain: about even at 2 300 grains, 1.4x faster at 4 600.
inline constexpr long kThreadsPayFromGrains = 3000;

struct BackendChoice {
  bool serial = false;  // run on Serial instead of OpenMP
  std::string why;      // for the console and summary.txt's backend_pick; empty: as asked
};

// backend_named: --backend given; threads_named: --threads or OMP_NUM_THREADS given; threads:
// OpenMP's thread count; ranks: the MPI ranks sharing the pile.
BackendChoice choose_host_backend(const Scene& scene, const std::string& restart_dir, bool backend_named,
                                  bool threads_named, int threads, int ranks);

// The grains a run of this scene starts with, read cheaply: a checkpoint's count, a LAMMPS data
// file's header, or a built pile's moving grains (its base, a fraction of them, left out).
long grains_at_start(const Scene& scene, const std::string& restart_dir);

}  // namespace bagnold
