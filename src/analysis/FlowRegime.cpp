#include "analysis/FlowRegime.hpp"

#include <cmath>
#include <sstream>

namespace bagnold {

const char* regime_name(FlowRegime r) {
  switch (r) {
    case FlowRegime::NoFlow: return "no_flow";
    case FlowRegime::Steady: return "steady";
    case FlowRegime::Unstable: return "unstable";
    default: return "transient";
  }
}

void RegimeMonitor::save(CheckpointWriter& w) const {
  w.put("monitor.samples", std::vector<FlowSample>(samples_.begin(), samples_.end()));
  w.put_value("monitor.started", started_);
  w.put("monitor.numbers", std::vector<double>{since_, next_block_end_, last_increase_, lowest_height_, steady_since_});
  w.put_value("monitor.growth_blocks", growth_blocks_);
  w.put_value("monitor.regime", regime_);
  w.put_string("monitor.reason", reason_);
}

void RegimeMonitor::load(const CheckpointReader& r) {
  const std::vector<FlowSample> samples = r.get<FlowSample>("monitor.samples");
  samples_.assign(samples.begin(), samples.end());
  started_ = r.get_value<bool>("monitor.started");
  const std::vector<double> n = r.get<double>("monitor.numbers");
  if (n.size() != 5) throw CheckpointError(r.path() + ": record 'monitor.numbers' has the wrong size");
  since_ = n[0], next_block_end_ = n[1], last_increase_ = n[2], lowest_height_ = n[3], steady_since_ = n[4];
  growth_blocks_ = r.get_value<int>("monitor.growth_blocks");
  regime_ = r.get_value<FlowRegime>("monitor.regime");
  reason_ = r.get_string("monitor.reason");
}

void RegimeMonitor::restart(double time) {
  started_ = true;
  samples_.clear();
  since_ = time;
  next_block_end_ = time + s_.window;
  growth_blocks_ = 0;
  last_increase_ = 0;
  regime_ = FlowRegime::Transient;
  steady_since_ = NAN;
  reason_ = "not yet a full window of samples since the tilt last changed";
}

void RegimeMonitor::add(const FlowSample& sample) {
  if (!started_) restart(sample.time);  // the run's first sample
  samples_.push_back(sample);
  while (!samples_.empty() && samples_.front().time < sample.time - s_.window) samples_.pop_front();
  if (sample.height < lowest_height_) lowest_height_ = sample.height;
  judge();
}

// Over the last window W: the means of its two halves, m1 and m2, and of the whole, m.
//   no flow   if every KE sample in the window is below stopped_ke;
//   steady    if |m2 - m1| <= tolerance m;
//   unstable  if m2 - m1 > tolerance m in `unstable_windows` consecutive non-overlapping windows,
//             each growing by at least (1 - tolerance) of the one before (accelerating, not
//             levelling off towards a plateau), or if the centre of mass rose by more than liftoff_rise of its
//             lowest height in the run (lifting off);
//   transient otherwise (decelerating, or not yet a full window since the tilt changed).
void RegimeMonitor::judge() {
  const FlowSample& last = samples_.back();
  std::ostringstream why;
  if (lowest_height_ > 0 && last.height > (1.0 + s_.liftoff_rise) * lowest_height_) {
    why << "the centre of mass rose from " << lowest_height_ << " to " << last.height << " d: lifting off";
    regime_ = FlowRegime::Unstable;
    steady_since_ = NAN;
    reason_ = why.str();
    return;
  }
  if (last.time - since_ < s_.window * (1.0 - 1e-9) || samples_.size() < 4) return;
  const double mid = last.time - 0.5 * s_.window;
  double sum1 = 0, sum2 = 0, peak = 0;
  int n1 = 0, n2 = 0;
  for (const FlowSample& f : samples_) {
    if (f.time < mid) sum1 += f.ke, ++n1;
    else sum2 += f.ke, ++n2;
    peak = std::max(peak, f.ke);
  }
  if (n1 == 0 || n2 == 0) return;
  const double m1 = sum1 / n1, m2 = sum2 / n2, m = (sum1 + sum2) / (n1 + n2);
  const double change = m > 0 ? (m2 - m1) / m : 0.0;

  if (last.time >= next_block_end_) {  // one growth verdict per non-overlapping window
    // Growth counts towards "accelerating" only while it is not slowing down: a flow approaching
    // its plateau grows by less in each window (concave), an accelerating one by as much or more.
    const double increase = m2 - m1;
    const bool not_slowing = growth_blocks_ == 0 || increase >= (1.0 - s_.tolerance) * last_increase_;
    growth_blocks_ = change > s_.tolerance && not_slowing ? growth_blocks_ + 1 : (change > s_.tolerance ? 1 : 0);
    last_increase_ = increase;
    next_block_end_ = last.time + s_.window;
  }
  if (peak < s_.stopped_ke) {
    why << "KE per grain stayed below " << s_.stopped_ke << " for a window of " << s_.window;
    regime_ = FlowRegime::NoFlow;
    steady_since_ = NAN;
  } else if (growth_blocks_ >= s_.unstable_windows) {
    why << "KE per grain grew by more than " << s_.tolerance << " of its mean in " << growth_blocks_
        << " consecutive windows (last: " << m1 << " -> " << m2 << "): accelerating";
    regime_ = FlowRegime::Unstable;
    steady_since_ = NAN;
  } else if (std::fabs(change) <= s_.tolerance) {
    why << "KE per grain " << m << " changed by " << change << " of its mean over a window of " << s_.window;
    if (regime_ != FlowRegime::Steady) steady_since_ = last.time - s_.window;
    regime_ = FlowRegime::Steady;
  } else {
    why << "KE per grain changed by " << change << " of its mean over the last window";
    regime_ = FlowRegime::Transient;
    steady_since_ = NAN;
  }
  reason_ = why.str();
}

}  // namespace bagnold
