#include "commands/JudgeCommand.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "analysis/EnergyBalance.hpp"
#include "analysis/FlowRegime.hpp"
#include "io/RunFile.hpp"
#include "run/Summary.hpp"

namespace bagnold {

namespace {

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  return cells;
}

}  // namespace

SteadySettings run_steady_settings(const std::string& run_dir, const std::string& scene) {
  if (!scene.empty()) return load_scene(scene).steady;
  if (std::filesystem::is_directory(run_dir))
    return load_scene((std::filesystem::path(run_dir) / "config.resolved.toml").string()).steady;
  return SteadySettings{};
}

int judge_command(const JudgeOptions& o) {
  const bool folder = std::filesystem::is_directory(o.run_dir);
  const std::filesystem::path thermo =
      folder ? std::filesystem::path(o.run_dir) / "thermo.csv" : std::filesystem::path(o.run_dir);
  const std::string summary = !o.summary.empty() ? o.summary
                              : folder           ? (std::filesystem::path(o.run_dir) / "summary.txt").string()
                                                 : std::string();
  std::ifstream in(thermo);
  if (!in) {
    std::fprintf(stderr, "bagnold judge: %s: cannot read it\n", thermo.c_str());
    return 2;
  }
  const std::string listed = summary.empty() ? "" : read_summary(summary)["moving_grains"];
  const long grains = o.grains > 0 ? o.grains : listed.empty() ? 0 : std::stol(listed);
  if (grains <= 0) {
    std::fprintf(stderr,
                 "bagnold judge: no summary.txt with moving_grains for %s (a run in progress?): give --grains N\n",
                 o.run_dir.c_str());
    return 2;
  }
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  auto column = [&](const char* name) {
    for (size_t k = 0; k < header.size(); ++k)
      if (header[k] == name) return static_cast<int>(k);
    return -1;
  };
  const int c_time = column("time"), c_ke = column("ke_trans"), c_rot = column("ke_rot"), c_theta = column("theta"),
            c_height = column("height");
  if (c_time < 0 || c_ke < 0 || c_rot < 0 || c_theta < 0 || c_height < 0) {
    std::fprintf(stderr, "bagnold judge: %s:1: expected the columns time, ke_trans, ke_rot, theta, height\n",
                 thermo.c_str());
    return 2;
  }
  // with the energy budget's columns (run.energy_budget), the power balance too
  const std::vector<std::string>& budget_names = TimeSeries::budget_names();
  std::vector<int> c_budget;
  bool has_budget = true;
  for (const std::string& name : budget_names) {
    c_budget.push_back(column(name.c_str()));
    has_budget = has_budget && c_budget.back() >= 0;
  }
  std::vector<BudgetSample> budget;
  RegimeMonitor monitor(o.steady);
  std::printf("judging %s with window %g, %d blocks, significance %g, tolerance %g%s\n", thermo.c_str(),
              o.steady.window, o.steady.blocks, o.steady.significance, o.steady.tolerance, o.overrides_note.c_str());
  double theta = NAN, time = NAN;
  FlowRegime last = FlowRegime::Transient;
  long row = 1;
  while (std::getline(in, line)) {
    ++row;
    const std::vector<std::string> c = split(line);
    if (c.size() < header.size()) {
      std::fprintf(stderr, "bagnold judge: %s:%ld: a short row (a run still writing it?): stopped there\n",
                   thermo.c_str(), row);
      break;
    }
    time = std::stod(c[c_time]);
    const double th = std::stod(c[c_theta]);
    if (!std::isnan(theta) && th != theta) {
      std::printf("  t = %g: theta %g -> %g; the regime was %s (%s)\n", time, theta, th, regime_name(monitor.regime()),
                  monitor.reason().c_str());
      monitor.restart(time);
    }
    theta = th;
    if (has_budget) {
      BudgetSample b;
      b.time = time;
      b.kinetic = std::stod(c[c_ke]) + std::stod(c[c_rot]);
      const auto fields = b.columns();
      for (size_t k = 0; k < fields.size(); ++k) *fields[k] = std::stod(c[c_budget[k]]);
      budget.push_back(b);
    }
    monitor.add({time, (std::stod(c[c_ke]) + std::stod(c[c_rot])) / grains, std::stod(c[c_height])});
    if (o.timeline && monitor.regime() != last)
      std::printf("  t = %g: %s (%s)\n", time, regime_name(monitor.regime()), monitor.reason().c_str());
    last = monitor.regime();
  }
  std::printf("end (t = %g): %s (%s)\nsteady since: %g\n", time, regime_name(monitor.regime()),
              monitor.reason().c_str(), monitor.steady_since());
  if (has_budget && !budget.empty()) {
    // the co-criterion (docs/regimes.md): over the last window, power in = power out within the
    // block error and the tolerance; at the angle the run ended at
    const double from = std::max(time - o.steady.window, monitor.tilt_changed_at());
    try {
      const PowerBalance b = power_balance(budget, from, time, o.steady.blocks);
      std::printf("energy budget: %s\nbudget balance: %s\n", b.text().c_str(),
                  b.balanced(o.steady.significance, o.steady.tolerance) ? "balanced" : "not balanced");
    } catch (const std::invalid_argument& e) {
      std::printf("energy budget: %s\n", e.what());
    }
  }
  return 0;
}

}  // namespace bagnold
