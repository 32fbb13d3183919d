#pragma once
// Which host backend a run takes when the user names none. One thread runs on Serial: the same
// kernels and bits, without the fork and join of an OpenMP parallel region around each of the
// step's kernel launches (OpenMP with one thread ran at 0.59 and 0.71 of Serial's speed on 566-
// and 1 150-grain piles; perf/README.md's change table). With no thread count named either, a
// pile below kThreadsPayFromGrains grains per rank also runs on Serial, where more threads save
// less than their parallel regions cost. A backend the user names is always kept.
#include <string>

#include "scene/Scene.hpp"

namespace bagnold {

// Grains per rank from which OpenMP on all cores beats one Serial thread: in
// perf/results/size_scan.md, 2 threads against Serial are 0.54-0.72 at 1 100-2 300 grains,
// 0.99-1.03 at 4 600-5 100 and 1.11-1.14 at 9 000-10 000; its fits put the break-even at
// 4 700-6 100.
inline constexpr long kThreadsPayFromGrains = 5000;

struct BackendChoice {
  bool serial = false;  // run on Serial instead of OpenMP
  std::string why;      // for the console and summary.txt's backend_pick; empty: as named
};

// backend_named: --backend given; threads_named: --threads or OMP_NUM_THREADS given; threads:
// OpenMP's thread count. grains_per_rank is asked for only when it decides.
template <class GrainsPerRank>
BackendChoice choose_host_backend(bool backend_named, bool threads_named, int threads,
                                  GrainsPerRank&& grains_per_rank) {
  if (backend_named) return {};
  if (threads == 1) return {true, "one thread: Serial, the same kernels without a parallel region around each"};
  if (threads_named) return {};
  const long n = grains_per_rank();
  const std::string count = "about " + std::to_string(n) + " grains per rank, ";
  if (n < kThreadsPayFromGrains)
    return {true, count + "below " + std::to_string(kThreadsPayFromGrains) + ", where " + std::to_string(threads) +
                      " threads save less than their parallel regions cost: Serial (perf/results/size_scan.md)"};
  return {false, count + "at least " + std::to_string(kThreadsPayFromGrains) + ": OpenMP on " +
                     std::to_string(threads) + " threads"};
}

// The grains a run of this scene starts with, without building it: a checkpoint's count (read on
// the caller's rank: the driver reads it on the root alone), a LAMMPS data file's header, or a
// built pile's moving grains (its base, a fraction of them, left out).
long grains_at_start(const Scene& scene, const std::string& restart_dir);

}  // namespace bagnold
