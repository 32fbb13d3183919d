#pragma once
#include <string>
#include <vector>

namespace bagnold {

// `bagnold sweep SCENE --vary KEY=v1,v2 [--vary ...] --out DIR`: the cartesian product of the
// varied scene keys, each case a child `bagnold run SCENE --set KEY=v ... --out DIR/cases/NAME`
// with its output in DIR/cases/NAME/log.txt, up to `jobs` at once. A case is done when its
// summary.txt exists (run writes it last, only on success): a rerun skips done cases and clears and
// reruns the others. At the end DIR/cases.csv and DIR/phase-diagram.png (gnuplot; the .gp script
// and .dat data lie next to it).
//
// Exit codes: 0 every case done; 1 some case failed (DIR/cases/NAME/failed.txt has its exit code);
// 2 bad arguments (nothing written); 128 + N when stopped by signal N (forwarded to the cases).
struct SweepOptions {
  std::string scene_path;
  std::vector<std::string> vary;  // "table.key=v1,v2,...", each value a TOML literal
  std::string out_dir;
  int jobs = 0;  // cases at once; 0: usable cores / threads_per_case, at least 1
  int threads_per_case = 1;
  long steps = -1;       // passed on as `--steps` when >= 0
  std::string chain;     // a varied key: each case warm-starts from its neighbour's checkpoint
  bool dry_run = false;  // print the estimated cost only
};

// argv0 is the fallback executable for the cases when /proc/self/exe cannot be read.
int sweep_command(const SweepOptions& options, const char* argv0);

}  // namespace bagnold
