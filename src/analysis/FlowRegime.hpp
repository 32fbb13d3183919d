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

// The kinetic energy's trend over one window: a least-squares line through the means of
// `blocks` equal blocks of time, so that its error comes from the scatter of block means (which
// are nearly independent once a block outlasts the flow's correlation time), not from the raw,
// correlated samples.
struct Trend {
  double mean = 0;   // mean of the block means
  double slope = 0;  // dE/dt
  double error = 0;  // standard error of the slope
  bool valid = false;
  // the change over the window that the slope makes, as a fraction of the mean
  double relative_change(double window) const { return mean > 0 ? slope * window / mean : 0.0; }
};
Trend kinetic_energy_trend(const std::deque<FlowSample>& samples, double t_end, double window, int blocks);

class RegimeMonitor {
 public:
  explicit RegimeMonitor(const SteadySettings& settings) : s_(settings) {}

  // The tilt changed at `time`: judge only what comes after it.
  void restart(double time);
  void add(const FlowSample& sample);

  FlowRegime regime() const { return regime_; }
  double steady_since() const { return steady_since_; }  // start of the current plateau; NaN if none
  double tilt_changed_at() const { return since_; }      // the last restart: where the judgement begins
  bool stopped() const { return regime_ == FlowRegime::NoFlow; }
  bool flowing() const { return !samples_.empty() && samples_.back().ke > s_.flowing_ke; }
  bool at_rest_now() const { return !samples_.empty() && samples_.back().ke < s_.stopped_ke; }  // not yet for a window
  std::string reason() const { return reason_; }  // why the last judgement was made, for the summary
  const Trend& trend() const { return trend_; }   // of the last full window

  void save(CheckpointWriter& w) const;  // everything but the settings, which come from the scene
  void load(const CheckpointReader& r);

 private:
  void judge();
  void count_growth(const Trend& t, double time);
  SteadySettings s_;
  std::deque<FlowSample> samples_;  // since the last restart, within one window
  bool started_ = false;
  double since_ = 0;                        // time of the last restart
  double next_block_end_ = 0;               // non-overlapping windows for the growth count
  double last_slope_ = 0, last_error_ = 0;  // the trend of the previous such window
  int growth_blocks_ = 0;
  double lowest_height_ = 1e300;  // densest state seen in the whole run (lift-off reference)
  FlowRegime regime_ = FlowRegime::Transient;
  double steady_since_ = std::nan("");
  Trend trend_;
  std::string reason_ = "not yet a full window of samples";
};

}  // namespace bagnold
