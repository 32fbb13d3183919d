#include "analysis/EnergyBalance.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace bagnold {

bool PowerBalance::balanced(double z, double tol) const {
  return std::abs(imbalance) <= z * error && std::abs(imbalance) <= tol * std::abs(power_in);
}

std::string PowerBalance::text() const {
  char line[512];
  std::snprintf(line, sizeof line,
                "power in %.6g, out %.6g, in - out %.4g +- %.2g (%d blocks, t = %g to %g); losses: friction %.1f %%, "
                "collisions %.1f %%, opened contacts %.1f %%; closure drift %.3g per time unit",
                power_in, power_out, imbalance, error, blocks, t_start, t_end, 100 * friction_share,
                100 * collision_share, 100 * opened_share, closure_rate);
  return line;
}

namespace {

// The row at or just before time t (rows are in time order).
size_t row_at(const std::vector<BudgetSample>& rows, double t) {
  size_t k = 0;
  while (k + 1 < rows.size() && rows[k + 1].time <= t + 1e-9 * std::abs(t)) ++k;
  return k;
}

}  // namespace

PowerBalance power_balance(const std::vector<BudgetSample>& rows, double t_start, double t_end, int blocks) {
  if (blocks < 2) throw std::invalid_argument("power balance: needs two blocks or more");
  PowerBalance b;
  b.blocks = blocks;
  const size_t first = row_at(rows, t_start), last = row_at(rows, t_end);
  if (rows.empty() || last <= first || (last - first) < static_cast<size_t>(2 * blocks))
    throw std::invalid_argument("power balance: fewer than two thermo rows per block in the window");
  const BudgetSample& a = rows[first];
  const BudgetSample& z = rows[last];
  b.t_start = a.time, b.t_end = z.time;
  const double span = z.time - a.time;
  auto out = [](const BudgetSample& s) { return s.losses() - s.hertz - s.turn; };
  b.power_in = (z.work_gravity - a.work_gravity) / span;
  b.power_out = (out(z) - out(a)) / span;
  b.imbalance = b.power_in - b.power_out;
  const double lost = z.losses() - a.losses();
  if (lost > 0) {
    b.friction_share = (z.friction - a.friction) / lost;
    b.collision_share = (z.normal_damping + z.tangential_damping - a.normal_damping - a.tangential_damping) / lost;
    b.opened_share = (z.opened - a.opened) / lost;
  }
  b.closure_rate = (z.closure - a.closure) / span;
  // the imbalance of each block, and the standard error of their mean
  std::vector<double> each;
  for (int k = 0; k < blocks; ++k) {
    const BudgetSample& p = rows[row_at(rows, a.time + span * k / blocks)];
    const BudgetSample& q = rows[row_at(rows, a.time + span * (k + 1) / blocks)];
    if (q.time <= p.time) continue;
    each.push_back(((q.work_gravity - p.work_gravity) - (out(q) - out(p))) / (q.time - p.time));
  }
  double mean = 0, var = 0;
  for (double e : each) mean += e / each.size();
  for (double e : each) var += (e - mean) * (e - mean) / (each.size() - 1);
  b.error = std::sqrt(var / each.size());
  return b;
}

}  // namespace bagnold
