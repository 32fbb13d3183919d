#pragma once
// theta(t) from the scene's [[tilt]] segments: holds, linear ramps and hysteresis scans. Segments
// that wait for an event (steady, stopped, flowing) read the RegimeMonitor; each new angle
// restarts the monitor so that a regime is judged only on what follows the change.
#include <cmath>
#include <string>
#include <vector>

#include "analysis/FlowRegime.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

class TiltSchedule {
 public:
  TiltSchedule(std::vector<TiltSegment> segments, double initial_theta);

  // The angle from `time` on; call once per step with the monitor as it stands.
  double update(double time, RegimeMonitor& monitor);

  double theta() const { return theta_; }
  bool finished() const { return segment_ >= segments_.size(); }
  double theta_stop() const { return theta_stop_; }  // hysteresis scan results; NaN until found
  double theta_flow() const { return theta_flow_; }
  const std::vector<std::string>& events() const { return events_; }  // "t = 120: theta 30 -> 22 (ramp)"

  void save(CheckpointWriter& w) const;  // the position in the schedule; the segments come from the scene
  void load(const CheckpointReader& r);

 private:
  void begin_segment(double time, RegimeMonitor& monitor);
  void next_segment(double time, RegimeMonitor& monitor, const std::string& why);
  void set(double time, double theta, RegimeMonitor& monitor, const std::string& why);
  bool waited_for(const TiltSegment& g, const RegimeMonitor& monitor) const;

  std::vector<TiltSegment> segments_;
  size_t segment_ = 0;
  bool begun_ = false;
  double theta_ = 0;
  double segment_start_ = 0;  // time the current segment (or scan step) began
  double ramp_from_ = 0;
  double ramp_duration_ = 0;
  bool scanning_up_ = false;
  double theta_stop_ = std::nan("");
  double theta_flow_ = std::nan("");
  std::vector<std::string> events_;
};

}  // namespace bagnold
