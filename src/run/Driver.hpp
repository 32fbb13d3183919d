#pragma once
// The host-side driver of `bagnold run`: scene -> simulation -> output folder.
#include <string>
#include <vector>

#include "base/Comm.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

struct RunOptions {
  std::string scene_path;
  long steps = -1;                     // override run.steps when >= 0
  std::string out_dir;                 // override output.dir when not empty
  long thermo_every = -1;              // override run.thermo_every when > 0
  bool progress = true;                // one-line live display, only on a terminal
  std::string backend = "default";     // "serial", "openmp", "cuda" or "default" (none named)
  bool threads_named = false;          // --threads or OMP_NUM_THREADS given
  std::string backend_pick;            // why the backend was picked (run/BackendChoice.hpp); empty: as asked
  double position_jitter = -1;         // override particles.position_jitter when >= 0
  std::vector<std::string> overrides;  // "table.key=value", applied to the scene file
  std::string restart_dir;             // continue the run whose checkpoint.bin is in this folder
  std::string from;                    // a warm start from this run folder or checkpoint (sets particles.warm_start)
  Comm comm = Comm::self();            // the ranks of an mpirun start (MpiSession)
};

// Runs a scene; returns the process exit code. Errors are printed, never half-written. With
// several ranks each runs this, and the root writes the output folder.
int run_scene(const RunOptions& options);

}  // namespace bagnold
