#pragma once
// The power balance of a run with the energy budget (run.energy_budget), from its thermo rows:
// over a window, the power gravity puts in against what the contacts dissipate, block by block,
// and how the dissipation splits between sliding friction and inelastic collisions.
#include <array>
#include <string>
#include <vector>

namespace bagnold {

// One thermo row's budget columns (thermo.csv: elastic ... closure) with its time and kinetic energy.
struct BudgetSample {
  double time = 0, kinetic = 0, elastic = 0, work_gravity = 0;
  double normal_damping = 0, tangential_damping = 0, friction = 0, opened = 0, hertz = 0, turn = 0, closure = 0;
  double losses() const { return normal_damping + tangential_damping + friction + opened; }
  // The budget's columns in the order of io/RunFile.hpp's TimeSeries::budget_names() (thermo.csv's
  // and run.h5's names), for the readers of either.
  std::array<double*, 9> columns() {
    return {&elastic, &work_gravity, &normal_damping, &tangential_damping, &friction, &opened, &hertz, &turn, &closure};
  }
};

struct PowerBalance {
  double t_start = 0, t_end = 0;
  double power_in = 0;         // gravity's power, averaged over the window
  double power_out = 0;        // the contacts' losses less the sources (Model H's stiffness change, u_t's turn)
  double imbalance = 0;        // power_in - power_out: the rate the kinetic and elastic energy grow at
  double error = 0;            // its standard error, from the scatter of the block means
  double friction_share = 0;   // of the losses: sliding at the Coulomb cap
  double collision_share = 0;  // the normal and tangential dashpots
  double opened_share = 0;     // elastic energy lost as contacts open
  double closure_rate = 0;     // the closure's drift over the window, per time unit: the integrator's error
  int blocks = 0;
  // balanced: no imbalance the noise cannot explain (|imbalance| <= z error) and none above tol of power_in
  bool balanced(double z, double tol) const;
  std::string text() const;
};

// Over the rows with t_start <= time <= t_end, in `blocks` blocks of equal time (a mean from
// the difference of each block's integrals). Throws std::invalid_argument with fewer than two
// rows per block.
PowerBalance power_balance(const std::vector<BudgetSample>& rows, double t_start, double t_end, int blocks);

}  // namespace bagnold
