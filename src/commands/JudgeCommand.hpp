#pragma once
// `bagnold judge RUN_DIR`: the run's flow regime judged again from its thermo.csv, by the same
// RegimeMonitor a run uses, with the scene's [steady] settings or others.
#include <string>

#include "scene/Scene.hpp"

namespace bagnold {

struct JudgeOptions {
  std::string run_dir;         // a run folder, or a thermo CSV file (then --grains or --summary)
  std::string summary;         // summary.txt to take moving_grains from (default: the run folder's)
  SteadySettings steady;       // the run's, then the command line's
  std::string overrides_note;  // which settings the command line changed, for the report
  long grains = 0;             // moving grains; 0: from summary.txt
  bool timeline = false;       // print every change of regime, not only the tilt changes and the end
};

// The defaults of `steady`: the scene's (a scene file, or a run folder's config.resolved.toml), or
// the built-in ones for a bare thermo file without a scene; the caller applies its own.
SteadySettings run_steady_settings(const std::string& run_dir, const std::string& scene = "");
int judge_command(const JudgeOptions& options);

}  // namespace bagnold
