#pragma once
// The energy budget's running account on the host (kernels/EnergyBudget.hpp books the terms):
// each rank's integrals of the per-step terms since the budget began, its contacts' elastic
// energy now and at the start, and the kinetic energy at the start. Summed over ranks it closes:
//   closure = (KE + E_elastic) - (KE + E_elastic at the start) - W_gravity + losses - sources,
// zero but for the integrator's error.
#include <array>
#include <vector>

#include "kernels/EnergyBudget.hpp"

namespace bagnold {

struct EnergyLedger {
  std::array<double, budget::Count> total{};  // sums over the steps (the elastic entries unused)
  double elastic = 0;                         // the contacts' elastic energy after the last step
  double elastic_start = 0;                   // before the first step
  double kinetic_start = 0;
  bool started = false;

  // The step's sums over this rank (budget_step_sums); the first one also fixes the start.
  void add_step(const double* step) {
    for (int t = 0; t < budget::Count; ++t)
      if (t != budget::ElasticBefore && t != budget::ElasticAfter) total[t] += step[t];
    if (!started) elastic_start = step[budget::ElasticBefore];
    started = true;
    elastic = step[budget::ElasticAfter];
  }
  // As one flat record (the checkpoint's, and what ranks add up).
  std::vector<double> values() const {
    std::vector<double> v(total.begin(), total.end());
    v.insert(v.end(), {elastic, elastic_start, kinetic_start, started ? 1.0 : 0.0});
    return v;
  }
  static EnergyLedger from(const std::vector<double>& v) {
    EnergyLedger l;
    for (int t = 0; t < budget::Count; ++t) l.total[t] = v.at(t);
    l.elastic = v.at(budget::Count);
    l.elastic_start = v.at(budget::Count + 1);
    l.kinetic_start = v.at(budget::Count + 2);
    l.started = v.at(budget::Count + 3) != 0;
    return l;
  }
};

// The budget of a thermo row, over every rank.
struct BudgetRow {
  double elastic = 0;       // the contacts' elastic energy now
  double work_gravity = 0;  // gravity's work since the start (the potential energy given up)
  double normal_damping = 0, tangential_damping = 0, friction = 0, opened = 0;  // losses since the start
  double hertz = 0, turn = 0;                                                   // sources since the start
  double closure = 0;  // (KE + elastic) - its start - work_gravity + losses - sources
  double losses() const { return normal_damping + tangential_damping + friction + opened; }

  static BudgetRow of(const EnergyLedger& sum, double kinetic_now) {
    BudgetRow r;
    r.elastic = sum.elastic;
    r.work_gravity = sum.total[budget::Gravity];
    r.normal_damping = sum.total[budget::NormalDamping];
    r.tangential_damping = sum.total[budget::TangentialDamping];
    r.friction = sum.total[budget::Friction];
    r.opened = sum.total[budget::Opened];
    r.hertz = sum.total[budget::Hertz];
    r.turn = sum.total[budget::Turn];
    r.closure = (kinetic_now + r.elastic) - (sum.kinetic_start + sum.elastic_start) - r.work_gravity + r.losses() -
                (r.hertz + r.turn);
    return r;
  }
};

}  // namespace bagnold
