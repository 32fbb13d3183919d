#pragma once
// `bagnold analyze RUN_DIR... [--out DIR]`: reads RUN_DIR/run.h5 (docs/output-format.md), writes
// RUN_DIR/analysis/{summary.json, summary.md, *.png with their .dat and .gp}; with several runs
// also the combined velocity-scaling and packing-against-tilt analysis in out_dir.
#include <limits>
#include <string>
#include <vector>

#include "analysis/Analysis.hpp"

namespace bagnold {

struct AnalyzeOptions {
  std::vector<std::string> run_dirs;  // each holds run.h5 (and optionally summary.txt)
  std::string out_dir;                // combined output of several runs; empty: "analysis-multi"
  // Bulk interval, heights above base_top (d); NaN: chosen from the profiles.
  double bulk_lo = std::numeric_limits<double>::quiet_NaN();
  double bulk_hi = std::numeric_limits<double>::quiet_NaN();
  // Profile windows starting before t_min are left out; NaN: summary.txt's steady_time when known.
  double t_min = std::numeric_limits<double>::quiet_NaN();
  // phi(theta) extrapolation: theta_r where the line reaches phi_max (NaN: 0.590 in 3D, 0.815 in 2D),
  // and the line's phi at theta_r when theta_r is given.
  double phi_max = std::numeric_limits<double>::quiet_NaN();
  double theta_r = std::numeric_limits<double>::quiet_NaN();
  bool plots = true;  // draw the PNGs (the .dat and .gp files are written regardless)
};

// 0 on success; 2 for a missing or malformed run.h5, or a run that cannot be analysed (message on
// stderr naming the file; nothing written); 1 when writing the results fails.
int analyze_command(const AnalyzeOptions& options);

// Reads RUN_DIR/run.h5 (and steady_time from RUN_DIR/summary.txt when present). Throws
// analysis::AnalysisError naming the file and what is missing.
analysis::RunData load_run(const std::string& run_dir);

}  // namespace bagnold
