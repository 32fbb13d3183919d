#include "run/TiltSchedule.hpp"

#include <algorithm>
#include <sstream>

namespace bagnold {

TiltSchedule::TiltSchedule(std::vector<TiltSegment> segments, double initial_theta)
    : segments_(std::move(segments)), theta_(initial_theta) {}

void TiltSchedule::save(CheckpointWriter& w) const {
  w.put_value("tilt.segment", static_cast<std::uint64_t>(segment_));
  w.put_value("tilt.begun", begun_);
  w.put_value("tilt.scanning_up", scanning_up_);
  w.put("tilt.numbers",
        std::vector<double>{theta_, segment_start_, ramp_from_, ramp_duration_, theta_stop_, theta_flow_});
  w.put_strings("tilt.events", events_);
}

void TiltSchedule::load(const CheckpointReader& r) {
  segment_ = static_cast<size_t>(r.get_value<std::uint64_t>("tilt.segment"));
  if (segment_ > segments_.size()) throw CheckpointError(r.path() + ": its tilt history is longer than the scene's");
  begun_ = r.get_value<bool>("tilt.begun");
  scanning_up_ = r.get_value<bool>("tilt.scanning_up");
  const std::vector<double> n = r.get<double>("tilt.numbers");
  if (n.size() != 6) throw CheckpointError(r.path() + ": record 'tilt.numbers' has the wrong size");
  theta_ = n[0], segment_start_ = n[1], ramp_from_ = n[2], ramp_duration_ = n[3], theta_stop_ = n[4],
  theta_flow_ = n[5];
  events_ = r.get_strings("tilt.events");
}

void TiltSchedule::set(double time, double theta, RegimeMonitor& monitor, const std::string& why) {
  std::ostringstream e;
  e << "t = " << time << ": theta " << theta_ << " -> " << theta << " (" << why << ")";
  events_.push_back(e.str());
  theta_ = theta;
  monitor.restart(time);
}

void TiltSchedule::begin_segment(double time, RegimeMonitor& monitor) {
  begun_ = true;
  segment_start_ = time;
  if (finished()) return;
  const TiltSegment& g = segments_[segment_];
  switch (g.kind) {
    case TiltSegment::Kind::Hold:
      if (std::isfinite(g.theta) && g.theta != theta_)
        set(time, g.theta, monitor, "hold");
      else
        monitor.restart(time);
      break;
    case TiltSegment::Kind::Ramp:
      if (std::isfinite(g.from) && g.from != theta_)
        set(time, g.from, monitor, "ramp start");
      else
        monitor.restart(time);  // "flowing" must be seen during the ramp, not before it
      ramp_from_ = theta_;
      ramp_duration_ = g.rate > 0 ? std::fabs(g.theta - theta_) / g.rate : g.duration;
      break;
    case TiltSegment::Kind::Scan:
      scanning_up_ = false;
      if (std::isfinite(g.theta) && g.theta != theta_)
        set(time, g.theta, monitor, "scan start");
      else
        monitor.restart(time);
      break;
  }
}

void TiltSchedule::next_segment(double time, RegimeMonitor& monitor, const std::string& why) {
  std::ostringstream e;
  e << "t = " << time << ": segment " << segment_ + 1 << " ends (" << why << ")";
  events_.push_back(e.str());
  ++segment_;
  begin_segment(time, monitor);
}

bool TiltSchedule::waited_for(const TiltSegment& g, const RegimeMonitor& monitor) const {
  using Until = TiltSegment::Until;
  switch (g.until) {
    case Until::Steady: return monitor.regime() == FlowRegime::Steady;
    case Until::Stopped: return monitor.stopped();
    case Until::Flowing: return monitor.flowing();
    case Until::Settled: return monitor.regime() == FlowRegime::Steady || monitor.stopped();
    default: return false;
  }
}

double TiltSchedule::update(double time, RegimeMonitor& monitor) {
  if (!begun_) begin_segment(time, monitor);
  // A zero-length segment ends at once; loop so that several can end in one step.
  for (int guard = 0; guard < 1000 && !finished(); ++guard) {
    const TiltSegment& g = segments_[segment_];
    const double elapsed = time - segment_start_;
    if (g.kind == TiltSegment::Kind::Hold) {
      if (waited_for(g, monitor))
        next_segment(time, monitor, "reached the awaited state");
      else if (elapsed >= g.duration)
        next_segment(time, monitor, g.until == TiltSegment::Until::Time ? "time" : "gave up waiting");
      else
        break;
    } else if (g.kind == TiltSegment::Kind::Ramp) {
      if (g.until == TiltSegment::Until::Flowing && monitor.flowing()) {
        set(time, theta_, monitor, "flow started");
        next_segment(time, monitor, "flow started");
      } else if (elapsed >= ramp_duration_) {
        set(time, g.theta, monitor, "ramp end");
        next_segment(time, monitor, "ramp end");
      } else {
        theta_ = ramp_from_ + (g.theta - ramp_from_) * (elapsed / ramp_duration_);
        break;
      }
    } else {  // hysteresis scan: down until it stops, then up until it flows
      if (!scanning_up_) {
        if (monitor.stopped()) {
          theta_stop_ = theta_;
          scanning_up_ = true;
          segment_start_ = time;
          set(time, theta_ + g.step, monitor, "scan: stopped, now raising");
        } else if (elapsed >= g.duration && !monitor.at_rest_now()) {
          // (a pile coming to rest as the step ends is given its full window: theta_stop is this angle)
          if (theta_ - g.step < g.lowest - 1e-12) {
            next_segment(time, monitor, "scan: still flowing at the lowest angle");
          } else {
            segment_start_ = time;
            set(time, theta_ - g.step, monitor, "scan: still flowing, lowering");
          }
        } else {
          break;
        }
      } else {
        if (monitor.flowing()) {
          theta_flow_ = theta_;
          next_segment(time, monitor, "scan: flowing again");
        } else if (elapsed >= g.duration) {
          if (theta_ + g.step > g.highest + 1e-12) {
            next_segment(time, monitor, "scan: still at rest at the highest angle");
          } else {
            segment_start_ = time;
            set(time, theta_ + g.step, monitor, "scan: at rest, raising");
          }
        } else {
          break;
        }
      }
    }
  }
  return theta_;
}

}  // namespace bagnold
