#include "analysis/Fits.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>

namespace bagnold::fit {

namespace {

constexpr double nan = std::numeric_limits<double>::quiet_NaN();

// The usable points of a fit: finite x and y, and (when weighted) a finite positive sigma.
struct Points {
  std::vector<double> x, y, sigma;  // sigma empty: unweighted
  std::size_t size() const { return x.size(); }
  bool weighted() const { return !sigma.empty(); }
};

Points usable_points(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma) {
  if (x.size() != y.size() || (!sigma.empty() && sigma.size() != x.size()))
    throw std::invalid_argument("fit: x, y and sigma differ in length");
  Points p;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) continue;
    if (!sigma.empty() && !(std::isfinite(sigma[i]) && sigma[i] > 0)) continue;
    p.x.push_back(x[i]);
    p.y.push_back(y[i]);
    if (!sigma.empty()) p.sigma.push_back(sigma[i]);
  }
  return p;
}

void require_points(const Points& p, int parameters, const char* what) {
  if (static_cast<int>(p.size()) < parameters)
    throw std::invalid_argument(std::string(what) + ": " + std::to_string(p.size()) + " usable points, need at least " +
                                std::to_string(parameters));
}

Eigen::VectorXd weights_sqrt(const Points& p) {
  Eigen::VectorXd w = Eigen::VectorXd::Ones(static_cast<Eigen::Index>(p.size()));
  for (std::size_t i = 0; i < p.sigma.size(); ++i) w[static_cast<Eigen::Index>(i)] = 1.0 / p.sigma[i];
  return w;
}

// Linear least squares y ~ X p with rows weighted by 1/sigma. cov is (X^T W X)^-1 when weighted,
// scaled by chi2 / dof when not (the residuals are then the only estimate of the noise).
struct LinearSolution {
  Eigen::VectorXd params;
  Eigen::MatrixXd cov;
  double chi2 = 0;
  int dof = 0;
};

LinearSolution solve_linear(const Eigen::MatrixXd& design, const Eigen::VectorXd& y, const Eigen::VectorXd& w_sqrt,
                            bool weighted) {
  const Eigen::MatrixXd xw = w_sqrt.asDiagonal() * design;
  const Eigen::VectorXd yw = w_sqrt.cwiseProduct(y);
  LinearSolution s;
  s.params = xw.colPivHouseholderQr().solve(yw);
  s.chi2 = (xw * s.params - yw).squaredNorm();
  s.dof = static_cast<int>(design.rows() - design.cols());
  s.cov = (xw.transpose() * xw).inverse();
  if (!weighted) s.cov *= s.dof > 0 ? s.chi2 / s.dof : nan;
  return s;
}

Eigen::VectorXd to_eigen(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

}  // namespace

double LinearFit::reduced_chi2() const { return dof > 0 ? chi2 / dof : nan; }

double LinearFit::sigma_at(double x) const {
  return std::sqrt(std::max(0.0, sigma_a * sigma_a + x * x * sigma_b * sigma_b + 2 * x * cov_ab));
}

double LinearFit::root(double y) const { return (y - a) / b; }

double LinearFit::sigma_root(double y) const {
  // x = (y - a) / b: dx/da = -1/b, dx/db = -(y - a)/b^2
  const double da = -1.0 / b, db = -(y - a) / (b * b);
  return std::sqrt(std::max(0.0, da * da * sigma_a * sigma_a + db * db * sigma_b * sigma_b + 2 * da * db * cov_ab));
}

LinearFit fit_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& sigma) {
  const Points p = usable_points(x, y, sigma);
  require_points(p, 2, "line fit");
  const auto n = static_cast<Eigen::Index>(p.size());
  Eigen::MatrixXd design(n, 2);
  design.col(0).setOnes();
  design.col(1) = to_eigen(p.x);
  const Eigen::VectorXd w = weights_sqrt(p), yv = to_eigen(p.y);
  const LinearSolution s = solve_linear(design, yv, w, p.weighted());

  LinearFit f;
  f.a = s.params[0];
  f.b = s.params[1];
  f.sigma_a = std::sqrt(s.cov(0, 0));
  f.sigma_b = std::sqrt(s.cov(1, 1));
  f.cov_ab = s.cov(0, 1);
  f.chi2 = s.chi2;
  f.n = static_cast<int>(n);
  f.dof = s.dof;
  f.weighted = p.weighted();
  const Eigen::VectorXd w2 = w.cwiseProduct(w);
  const double y_mean = w2.dot(yv) / w2.sum();
  const double total = w2.dot((yv.array() - y_mean).square().matrix());
  f.r2 = total > 0 ? 1.0 - s.chi2 / total : nan;
  return f;
}

ProportionalFit fit_through_origin(const std::vector<double>& x, const std::vector<double>& y,
                                   const std::vector<double>& sigma) {
  const Points p = usable_points(x, y, sigma);
  require_points(p, 1, "fit through the origin");
  const auto n = static_cast<Eigen::Index>(p.size());
  const Eigen::MatrixXd design = to_eigen(p.x);
  const LinearSolution s = solve_linear(design, to_eigen(p.y), weights_sqrt(p), p.weighted());
  ProportionalFit f;
  f.b = s.params[0];
  f.sigma_b = std::sqrt(s.cov(0, 0));
  f.chi2 = s.chi2;
  f.n = static_cast<int>(n);
  f.dof = s.dof;
  f.weighted = p.weighted();
  return f;
}

PowerLawFit fit_power_law(const std::vector<double>& x, const std::vector<double>& y,
                          const std::vector<double>& sigma) {
  std::vector<double> lx, ly, ls;
  for (std::size_t i = 0; i < x.size() && i < y.size(); ++i) {
    if (!(x[i] > 0 && y[i] > 0)) continue;
    lx.push_back(std::log(x[i]));
    ly.push_back(std::log(y[i]));
    if (!sigma.empty()) ls.push_back(sigma[i] / y[i]);  // d(log y) = dy / y
  }
  PowerLawFit f;
  f.log_log = fit_line(lx, ly, ls);
  f.alpha = f.log_log.b;
  f.sigma_alpha = f.log_log.sigma_b;
  f.c = std::exp(f.log_log.a);
  f.sigma_log_c = f.log_log.sigma_a;
  return f;
}

double ExponentialApproachFit::at(double s) const { return y_inf + (y0 - y_inf) * std::exp(-s / delta); }

namespace {

// At fixed delta the model is linear: y = y_inf (1 - e) + y0 e with e = exp(-s / delta).
struct ProjectedFit {
  double y_inf = 0, y0 = 0, chi2 = std::numeric_limits<double>::infinity();
};

ProjectedFit fit_at_delta(const Points& p, const Eigen::VectorXd& w, double delta) {
  const auto n = static_cast<Eigen::Index>(p.size());
  Eigen::MatrixXd design(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double e = std::exp(-p.x[static_cast<std::size_t>(i)] / delta);
    design(i, 0) = 1.0 - e;
    design(i, 1) = e;
  }
  const Eigen::MatrixXd xw = w.asDiagonal() * design;
  const Eigen::VectorXd yw = w.cwiseProduct(to_eigen(p.y));
  const Eigen::VectorXd params = xw.colPivHouseholderQr().solve(yw);
  ProjectedFit f;
  f.y_inf = params[0];
  f.y0 = params[1];
  f.chi2 = (xw * params - yw).squaredNorm();
  if (!std::isfinite(f.chi2)) f.chi2 = std::numeric_limits<double>::infinity();
  return f;
}

// Minimum of f over [lo, hi] (in log delta) by golden section.
double golden_section(const std::function<double(double)>& f, double lo, double hi) {
  const double r = (std::sqrt(5.0) - 1) / 2;
  double c = hi - r * (hi - lo), d = lo + r * (hi - lo);
  double fc = f(c), fd = f(d);
  for (int i = 0; i < 200 && hi - lo > 1e-12 * (1 + std::abs(lo)); ++i) {
    if (fc < fd) {
      hi = d, d = c, fd = fc;
      c = hi - r * (hi - lo), fc = f(c);
    } else {
      lo = c, c = d, fc = fd;
      d = lo + r * (hi - lo), fd = f(d);
    }
  }
  return (lo + hi) / 2;
}

}  // namespace

ExponentialApproachFit fit_exponential_approach(const std::vector<double>& s, const std::vector<double>& y,
                                                const std::vector<double>& sigma, double delta_min, double delta_max) {
  const Points p = usable_points(s, y, sigma);
  require_points(p, 3, "exponential fit");
  const Eigen::VectorXd w = weights_sqrt(p);
  const auto [s_min, s_max] = std::minmax_element(p.x.begin(), p.x.end());
  const double range = *s_max - *s_min;
  if (!(range > 0)) throw std::invalid_argument("exponential fit: all points at the same s");
  if (!(delta_min > 0)) delta_min = 1e-3 * range;
  if (!(delta_max > delta_min)) delta_max = 10 * range;

  // Coarse scan in log delta (chi2(delta) can have several minima), then golden section around the best.
  const int scan = 240;
  const double l0 = std::log(delta_min), l1 = std::log(delta_max), step = (l1 - l0) / scan;
  auto chi2_of = [&](double log_delta) { return fit_at_delta(p, w, std::exp(log_delta)).chi2; };
  int best = 0;
  double best_chi2 = std::numeric_limits<double>::infinity();
  for (int k = 0; k <= scan; ++k) {
    const double c = chi2_of(l0 + k * step);
    if (c < best_chi2) best_chi2 = c, best = k;
  }
  const double log_delta =
      golden_section(chi2_of, l0 + std::max(0, best - 1) * step, l0 + std::min(scan, best + 1) * step);

  ExponentialApproachFit f;
  f.delta = std::exp(log_delta);
  const ProjectedFit lin = fit_at_delta(p, w, f.delta);
  f.y_inf = lin.y_inf;
  f.y0 = lin.y0;
  f.chi2 = lin.chi2;
  f.n = static_cast<int>(p.size());
  f.dof = f.n - 3;
  f.weighted = p.weighted();
  f.delta_at_scan_edge = best == 0 || best == scan;

  // Covariance from the Jacobian of the full three-parameter model at the optimum.
  Eigen::MatrixXd jac(f.n, 3);
  for (int i = 0; i < f.n; ++i) {
    const double si = p.x[static_cast<std::size_t>(i)], e = std::exp(-si / f.delta);
    jac(i, 0) = (1.0 - e) * w[i];
    jac(i, 1) = e * w[i];
    jac(i, 2) = (f.y0 - f.y_inf) * e * si / (f.delta * f.delta) * w[i];
  }
  Eigen::MatrixXd cov = (jac.transpose() * jac).inverse();
  if (!f.weighted) cov *= f.dof > 0 ? f.chi2 / f.dof : nan;
  f.sigma_y_inf = std::sqrt(cov(0, 0));
  f.sigma_y0 = std::sqrt(cov(1, 1));
  f.sigma_delta = std::sqrt(cov(2, 2));
  return f;
}

BlockStats block_average(const std::vector<double>& block_values) {
  BlockStats b;
  double sum = 0;
  for (double v : block_values)
    if (std::isfinite(v)) sum += v, ++b.blocks;
  if (b.blocks == 0) return {nan, nan, 0};
  b.mean = sum / b.blocks;
  if (b.blocks < 2) {
    b.error = nan;
    return b;
  }
  double squares = 0;
  for (double v : block_values)
    if (std::isfinite(v)) squares += (v - b.mean) * (v - b.mean);
  b.error = std::sqrt(squares / (b.blocks - 1) / b.blocks);
  return b;
}

std::vector<BlockStats> block_average_profiles(const std::vector<std::vector<double>>& blocks) {
  if (blocks.empty()) return {};
  const std::size_t bins = blocks.front().size();
  std::vector<BlockStats> out(bins);
  std::vector<double> column(blocks.size());
  for (std::size_t i = 0; i < bins; ++i) {
    for (std::size_t k = 0; k < blocks.size(); ++k) {
      if (blocks[k].size() != bins) throw std::invalid_argument("block_average_profiles: blocks differ in length");
      column[k] = blocks[k][i];
    }
    out[i] = block_average(column);
  }
  return out;
}

}  // namespace bagnold::fit
