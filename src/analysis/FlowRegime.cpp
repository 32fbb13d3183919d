#include "analysis/FlowRegime.hpp"

#include <cmath>
#include <sstream>
#include <vector>

namespace bagnold {

const char* regime_name(FlowRegime r) {
  switch (r) {
    case FlowRegime::NoFlow: return "no_flow";
    case FlowRegime::Steady: return "steady";
    case FlowRegime::Unstable: return "unstable";
    default: return "transient";
  }
}

Trend kinetic_energy_trend(const std::deque<FlowSample>& samples, double t_end, double window, int blocks) {
  Trend trend;
  const double t0 = t_end - window;
  std::vector<double> sum(blocks, 0.0), count(blocks, 0.0);
  for (const FlowSample& f : samples) {
    if (f.time < t0 - 1e-9 * window) continue;
    const int b = std::min(blocks - 1, std::max(0, static_cast<int>((f.time - t0) / window * blocks)));
    sum[b] += f.ke;
    count[b] += 1;
  }
  // each block's mean at its centre; the line through them by least squares
  double st = 0, se = 0, n = 0;
  std::vector<double> t(blocks), e(blocks);
  for (int b = 0; b < blocks; ++b) {
    if (count[b] == 0) return trend;  // a block without samples: too few rows for this window
    t[b] = t0 + (b + 0.5) * window / blocks;
    e[b] = sum[b] / count[b];
    st += t[b], se += e[b], n += 1;
  }
  const double tm = st / n, em = se / n;
  double stt = 0, ste = 0;
  for (int b = 0; b < blocks; ++b) stt += (t[b] - tm) * (t[b] - tm), ste += (t[b] - tm) * (e[b] - em);
  trend.mean = em;
  trend.slope = ste / stt;
  double residual = 0;
  for (int b = 0; b < blocks; ++b) {
    const double r = e[b] - em - trend.slope * (t[b] - tm);
    residual += r * r;
  }
  trend.error = std::sqrt(residual / (n - 2) / stt);
  trend.valid = true;
  return trend;
}

void RegimeMonitor::save(CheckpointWriter& w) const {
  w.put("monitor.samples", std::vector<FlowSample>(samples_.begin(), samples_.end()));
  w.put_value("monitor.started", started_);
  w.put("monitor.numbers",
        std::vector<double>{since_, next_block_end_, last_slope_, lowest_height_, steady_since_, last_error_});
  w.put_value("monitor.growth_blocks", growth_blocks_);
  w.put_value("monitor.regime", regime_);
  w.put_value("monitor.trend", trend_);
  w.put_string("monitor.reason", reason_);
}

void RegimeMonitor::load(const CheckpointReader& r) {
  const std::vector<FlowSample> samples = r.get<FlowSample>("monitor.samples");
  samples_.assign(samples.begin(), samples.end());
  started_ = r.get_value<bool>("monitor.started");
  const std::vector<double> n = r.get<double>("monitor.numbers");
  // (5 numbers: a checkpoint of the two-halves criterion, whose growth count is not a trend's;
  // the count starts again)
  if (n.size() != 6 && n.size() != 5) throw CheckpointError(r.path() + ": record 'monitor.numbers' has the wrong size");
  since_ = n[0], next_block_end_ = n[1], lowest_height_ = n[3], steady_since_ = n[4];
  last_slope_ = n.size() == 6 ? n[2] : 0.0, last_error_ = n.size() == 6 ? n[5] : 0.0;
  growth_blocks_ = n.size() == 6 ? r.get_value<int>("monitor.growth_blocks") : 0;
  regime_ = r.get_value<FlowRegime>("monitor.regime");
  trend_ = r.has("monitor.trend") ? r.get_value<Trend>("monitor.trend") : Trend{};
  reason_ = r.get_string("monitor.reason");
}

void RegimeMonitor::restart(double time) {
  started_ = true;
  samples_.clear();
  since_ = time;
  next_block_end_ = time + s_.window;
  growth_blocks_ = 0;
  last_slope_ = last_error_ = 0;
  regime_ = FlowRegime::Transient;
  steady_since_ = NAN;
  trend_ = Trend{};
  reason_ = "not yet a full window of samples since the tilt last changed";
}

void RegimeMonitor::add(const FlowSample& sample) {
  if (!started_) restart(sample.time);  // the run's first sample
  samples_.push_back(sample);
  while (!samples_.empty() && samples_.front().time < sample.time - s_.window * (1 + 1e-9)) samples_.pop_front();
  if (sample.height < lowest_height_) lowest_height_ = sample.height;
  judge();
}

// One growth verdict per non-overlapping window: growth (a slope significantly above zero that
// changes the mean by more than the tolerance over a window) counts towards "accelerating" only
// while it does not slow down beyond the slopes' errors. A flow approaching its plateau grows
// less in each window (concave); an accelerating one as much or more.
void RegimeMonitor::count_growth(const Trend& t, double time) {
  if (time < next_block_end_) return;
  const bool grows = t.slope > s_.significance * t.error && t.relative_change(s_.window) > s_.tolerance;
  const bool not_slowing =
      growth_blocks_ == 0 ||
      t.slope >= last_slope_ - s_.significance * std::sqrt(t.error * t.error + last_error_ * last_error_);
  growth_blocks_ = grows ? (not_slowing ? growth_blocks_ + 1 : 1) : 0;
  last_slope_ = t.slope, last_error_ = t.error;
  next_block_end_ = time + s_.window;
}

// Over the last window W of samples since the tilt last changed, the trend (slope b with its
// block error sigma, mean m):
//   no flow   if every KE sample in the window is below stopped_ke;
//   unstable  after `unstable_windows` consecutive windows of growth (count_growth), or if the
//             centre of mass rose by more than liftoff_rise of its lowest height (lifting off);
//   steady    if |b| <= significance sigma (no trend at that confidence) and |b| W <= tolerance m;
//   transient otherwise (still relaxing, decelerating, or not yet a full window).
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
  if (last.time - since_ < s_.window * (1.0 - 1e-9)) return;
  const Trend t = kinetic_energy_trend(samples_, last.time, s_.window, s_.blocks);
  if (!t.valid) return;
  trend_ = t;
  count_growth(t, last.time);
  double peak = 0;
  for (const FlowSample& f : samples_) peak = std::max(peak, f.ke);
  const double change = t.relative_change(s_.window);
  why << "KE per grain " << t.mean << ", trend " << t.slope << " +- " << t.error << " per time unit (" << change
      << " of the mean over a window of " << s_.window << ")";
  if (peak < s_.stopped_ke) {
    why.str("");
    why << "KE per grain stayed below " << s_.stopped_ke << " for a window of " << s_.window;
    regime_ = FlowRegime::NoFlow;
    steady_since_ = NAN;
  } else if (growth_blocks_ >= s_.unstable_windows) {
    why << ": grew in " << growth_blocks_ << " consecutive windows without slowing: accelerating";
    regime_ = FlowRegime::Unstable;
    steady_since_ = NAN;
  } else if (std::fabs(t.slope) <= s_.significance * t.error && std::fabs(change) <= s_.tolerance) {
    why << ": no trend";
    if (regime_ != FlowRegime::Steady) steady_since_ = last.time - s_.window;
    regime_ = FlowRegime::Steady;
  } else {
    why << (std::fabs(t.slope) > s_.significance * t.error ? ": a trend"
                                                           : ": no significant trend, but too large a change");
    regime_ = FlowRegime::Transient;
    steady_since_ = NAN;
  }
  reason_ = why.str();
}

}  // namespace bagnold
