#pragma once
// Least-squares fits and block averages for the analysis of run outputs (host-only, Eigen).
//
// Error convention: with per-point standard errors (sigma, all finite and > 0) the parameter
// errors come from the given sigmas (chi2 tells whether they are believable); without them the
// points get equal weights and the errors are scaled by the residual variance chi2 / dof.
#include <cstddef>
#include <vector>

namespace bagnold::fit {

// y = a + b x
struct LinearFit {
  double a = 0, b = 0;
  double sigma_a = 0, sigma_b = 0, cov_ab = 0;
  double chi2 = 0;  // weighted residual sum of squares (plain RSS when unweighted)
  double r2 = 0;    // coefficient of determination
  int n = 0, dof = 0;
  bool weighted = false;
  double reduced_chi2() const;
  double at(double x) const { return a + b * x; }
  double sigma_at(double x) const;    // standard error of a + b x
  double root(double y) const;        // x where a + b x = y
  double sigma_root(double y) const;  // its standard error (first order)
};

// y = b x
struct ProportionalFit {
  double b = 0, sigma_b = 0, chi2 = 0;
  int n = 0, dof = 0;
  bool weighted = false;
};

// y = c x^alpha, fitted as log y = log c + alpha log x
struct PowerLawFit {
  double c = 0, alpha = 0, sigma_alpha = 0, sigma_log_c = 0;
  LinearFit log_log;
};

// y(s) = y_inf + (y0 - y_inf) exp(-s / delta)
struct ExponentialApproachFit {
  double y_inf = 0, y0 = 0, delta = 0;
  double sigma_y_inf = 0, sigma_y0 = 0, sigma_delta = 0;
  double chi2 = 0;
  int n = 0, dof = 0;
  bool weighted = false;
  bool delta_at_scan_edge = false;  // the optimum lies at the end of the scanned range: delta not determined
  double at(double s) const;
};

// Mean over blocks (e.g. profile windows) and the standard error of that mean,
// sqrt(var / n) with the n - 1 variance; NaN blocks are skipped; error NaN for fewer than two.
struct BlockStats {
  double mean = 0, error = 0;
  int blocks = 0;
};

// Empty sigma: unweighted. Points with a non-finite x, y (or sigma) are dropped.
// Throws std::invalid_argument when fewer points remain than parameters + 1.
LinearFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma = {});
ProportionalFit fit_through_origin(const std::vector<double>& x, const std::vector<double>& y,
                                   const std::vector<double>& sigma = {});
// Points with x <= 0 or y <= 0 are dropped; sigma is the error of y (propagated to log y).
PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y,
                          const std::vector<double>& sigma = {});
// Variable projection: delta by a log-spaced scan then golden section over [delta_min, delta_max]
// (defaults, when <= 0: 1e-3 and 10 times the range of s), y_inf and y0 by linear least squares at
// each delta. Parameter errors from the Jacobian of the full model at the optimum.
ExponentialApproachFit fit_exponential_approach(const std::vector<double>& s, const std::vector<double>& y,
                                                const std::vector<double>& sigma = {}, double delta_min = 0,
                                                double delta_max = 0);

BlockStats block_average(const std::vector<double>& block_values);
// blocks[k][i]: value of bin i in block k; one BlockStats per bin.
std::vector<BlockStats> block_average_profiles(const std::vector<std::vector<double>>& blocks);

}  // namespace bagnold::fit
