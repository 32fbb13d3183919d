#pragma once
// Steady state and flow regime from the kinetic-energy time series (criterion: docs/regimes.md).
// Host-only: it sees one sample per thermo row, never the particles.
#include <cmath>
#include <deque>
#include <string>

#include "io/Checkpoint.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

enum class FlowRegime { Transient, NoFlow, Steady, Unstable };
const char* regime_name(FlowRegime r);  // "transient", "no_flow", "steady", "unstable"

struct FlowSample {
  double time = 0;
  double ke = 0;      // kinetic energy (translational + rotational) per moving grain, in m g d
  double height = 0;  // centre of mass of the moving grains above the base, in d
};

class RegimeMonitor {
 public:
  explicit RegimeMonitor(const SteadySettings& settings) : s_(settings) {}

  // The tilt changed at `time`: judge only what comes after it.
  void restart(double time);
  void add(const FlowSample& sample);

  FlowRegime regime() const { return regime_; }
  double steady_since() const { return steady_since_; }  // start of the current plateau; NaN if none
  bool stopped() const { return regime_ == FlowRegime::NoFlow; }
  bool flowing() const { return !samples_.empty() && samples_.back().ke > s_.flowing_ke; }
  bool at_rest_now() const { return !samples_.empty() && samples_.back().ke < s_.stopped_ke; }  // not yet for a window
  std::string reason() const { return reason_; }  // why the last judgement was made, for the summary

  void save(CheckpointWriter& w) const;  // everything but the settings, which come from the scene
  void load(const CheckpointReader& r);

 private:
  void judge();
  SteadySettings s_;
  std::deque<FlowSample> samples_;  // since the last restart, within one window
  bool started_ = false;
  double since_ = 0;                // time of the last restart
  double next_block_end_ = 0;       // non-overlapping windows for the growth count
  double last_increase_ = 0;        // m2 - m1 of the previous window
  int growth_blocks_ = 0;
  double lowest_height_ = 1e300;    // densest state seen in the whole run (lift-off reference)
  FlowRegime regime_ = FlowRegime::Transient;
  double steady_since_ = std::nan("");
  std::string reason_ = "not yet a full window of samples";
};

}  // namespace bagnold
