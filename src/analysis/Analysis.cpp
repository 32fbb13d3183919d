#include "analysis/Analysis.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>

namespace bagnold::analysis {

namespace {

constexpr double pi = 3.14159265358979323846;
constexpr double nan = not_a_number;
double degrees(double radians) { return radians * 180.0 / pi; }
double radians(double degrees) { return degrees * pi / 180.0; }

enum Component { XX = 0, XY = 1, XZ = 2, YX = 3, YY = 4, YZ = 5, ZX = 6, ZY = 7, ZZ = 8 };
// The shear stress in the paper's sign, positive for flow down +x. run.h5 stores r_a F_b with
// compression positive (docs/output-format.md): the grains below hold those above back, so its xz
// and zx components are negative in downhill flow. The paper quotes sigma_xz / sigma_zz = +tan theta;
// its sign is that of the mirror image x -> -x, which leaves every other quantity used here alone.
double symmetric_xz(const Tensor& s) { return -0.5 * (s[XZ] + s[ZX]); }

using BinValue = std::function<double(const ProfileWindow&, std::size_t)>;

// Per-bin block average over the windows of a quantity computed from one window's profiles.
Profile profile_of(const std::vector<const ProfileWindow*>& windows, std::size_t bins, const BinValue& value) {
  std::vector<std::vector<double>> blocks(windows.size(), std::vector<double>(bins));
  for (std::size_t k = 0; k < windows.size(); ++k)
    for (std::size_t i = 0; i < bins; ++i) blocks[k][i] = value(*windows[k], i);
  Profile p;
  for (const fit::BlockStats& b : fit::block_average_profiles(blocks)) {
    p.mean.push_back(b.mean);
    p.error.push_back(b.error);
  }
  return p;
}

Value to_value(const fit::BlockStats& b) { return {b.mean, b.error}; }

// Bulk mean of a per-bin quantity: each window's mean over the bulk bins is one block.
Value bulk_mean(const std::vector<const ProfileWindow*>& windows, const std::vector<std::size_t>& bulk,
                const BinValue& value) {
  std::vector<double> per_window;
  for (const ProfileWindow* w : windows) {
    double sum = 0;
    int n = 0;
    for (std::size_t i : bulk) {
      const double v = value(*w, i);
      if (std::isfinite(v)) sum += v, ++n;
    }
    per_window.push_back(n ? sum / n : nan);
  }
  return to_value(fit::block_average(per_window));
}

// The errors of a profile, usable as fit weights only when every one of the given bins has one.
std::vector<double> weights_or_none(const std::vector<double>& errors) {
  for (double e : errors)
    if (!(std::isfinite(e) && e > 0)) return {};
  return errors;
}

std::vector<double> pick(const std::vector<double>& v, const std::vector<std::size_t>& bins) {
  std::vector<double> out;
  for (std::size_t i : bins) out.push_back(v[i]);
  return out;
}

double median(std::vector<double> v) {
  if (v.empty()) return nan;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// Highest height where phi is above `threshold`, interpolated linearly to the crossing with the bin above.
double surface_height(const std::vector<double>& height, const std::vector<double>& phi, double threshold) {
  for (std::size_t i = phi.size(); i-- > 0;) {
    if (!(phi[i] > threshold)) continue;
    if (i + 1 == phi.size()) return height[i];
    const double t = (phi[i] - threshold) / (phi[i] - phi[i + 1]);
    return height[i] + t * (height[i + 1] - height[i]);
  }
  return nan;
}

std::vector<std::size_t> bins_between(const std::vector<double>& height, double lo, double hi) {
  std::vector<std::size_t> bins;
  for (std::size_t i = 0; i < height.size(); ++i)
    if (height[i] >= lo && height[i] <= hi) bins.push_back(i);
  return bins;
}

// Windows to average: from t_min (or the steady time) on, at the tilt of the last of them.
std::vector<const ProfileWindow*> select_windows(const RunData& run, const AnalysisOptions& options, RunAnalysis& out) {
  double t_min = options.t_min;
  std::string why = "t_min option";
  if (!std::isfinite(t_min) && std::isfinite(run.steady_time)) t_min = run.steady_time, why = "steady_time";
  std::vector<int> chosen;
  for (std::size_t k = 0; k < run.windows.size(); ++k)
    if (!std::isfinite(t_min) || run.windows[k].t_start >= t_min - 1e-9) chosen.push_back(static_cast<int>(k));
  if (chosen.empty() && !run.windows.empty() && why == "steady_time") {
    out.notes.push_back("no profile window starts after steady_time; using every window at the final tilt");
    for (std::size_t k = 0; k < run.windows.size(); ++k) chosen.push_back(static_cast<int>(k));
  }
  if (chosen.empty())
    throw AnalysisError(run.name + ": no profile window" +
                        (std::isfinite(t_min) ? " starting at or after t = " + std::to_string(t_min) : std::string()));
  const double final_theta = run.windows[static_cast<std::size_t>(chosen.back())].theta_deg;
  std::vector<const ProfileWindow*> windows;
  for (int k : chosen)
    if (std::abs(run.windows[static_cast<std::size_t>(k)].theta_deg - final_theta) < 1e-6) {
      windows.push_back(&run.windows[static_cast<std::size_t>(k)]);
      out.windows_used.push_back(k);
    }
  out.notes.push_back(std::to_string(windows.size()) + " of " + std::to_string(run.windows.size()) +
                      " profile windows averaged" +
                      (std::isfinite(t_min) ? " (t_start >= " + std::to_string(t_min) + ", from " + why + ")" : "") +
                      ", all at the final tilt");
  return windows;
}

void check_shapes(const RunData& run) {
  const std::size_t bins = run.z.size();
  if (bins < 4) throw AnalysisError(run.name + ": fewer than 4 profile bins");
  for (const ProfileWindow& w : run.windows) {
    if (w.phi.size() != bins || w.rho.size() != bins || w.vx.size() != bins || w.shear_rate.size() != bins)
      throw AnalysisError(run.name + ": a profile window whose fields differ in length from z");
    if (run.has_stress && (w.stress.size() != bins || w.stress_kinetic.size() != bins))
      throw AnalysisError(run.name + ": a profile window without a stress tensor per bin");
  }
}

// Sets the bulk interval from surface and margins; `scale` is the height the 15% margin refers to.
void choose_bulk(RunAnalysis& a, const AnalysisOptions& options, double d, double scale) {
  const double margin = std::max(3 * d, 0.15 * scale);
  a.bulk_lo = std::isfinite(options.bulk_lo) ? options.bulk_lo : margin;
  a.bulk_hi = std::isfinite(options.bulk_hi) ? options.bulk_hi : a.surface_height - margin;
  a.bulk_from_options = std::isfinite(options.bulk_lo) || std::isfinite(options.bulk_hi);
}

std::vector<std::size_t> bulk_bins(const RunAnalysis& a, const std::string& name) {
  std::vector<std::size_t> bins = bins_between(a.height, a.bulk_lo, a.bulk_hi);
  if (bins.size() < 3)
    throw AnalysisError(name + ": the bulk interval [" + std::to_string(a.bulk_lo) + ", " + std::to_string(a.bulk_hi) +
                        "] above the base holds " + std::to_string(bins.size()) +
                        " bins (need 3): pile too thin, or override the bulk");
  return bins;
}

double bulk_average(const std::vector<double>& v, const std::vector<std::size_t>& bins) {
  double sum = 0;
  int n = 0;
  for (std::size_t i : bins)
    if (std::isfinite(v[i])) sum += v[i], ++n;
  return n ? sum / n : nan;
}

// Bulk phi -> surface -> bulk interval, twice (the first bulk phi is a median guess).
void find_surface_and_bulk(RunAnalysis& a, const RunData& run, const AnalysisOptions& options) {
  std::vector<double> pile_phi;
  for (std::size_t i = 0; i < a.height.size(); ++i)
    if (a.height[i] > 0 && a.phi.mean[i] > 0) pile_phi.push_back(a.phi.mean[i]);
  double plateau = median(pile_phi);
  if (!(plateau > 0)) throw AnalysisError(run.name + ": no grains above the base in the profiles");
  for (int pass = 0; pass < 2; ++pass) {
    a.surface_height = surface_height(a.height, a.phi.mean, options.surface_fraction * plateau);
    choose_bulk(a, options, run.grain_diameter, a.surface_height);
    plateau = bulk_average(a.phi.mean, bulk_bins(a, run.name));
  }
}

void analyze_effective_height(RunAnalysis& a, const RunData& run, const std::vector<std::size_t>& bulk) {
  const std::vector<double> szz = pick(a.sigma_zz.mean, bulk);
  a.sigma_zz_fit = fit::fit_line(pick(a.height, bulk), szz, weights_or_none(pick(a.sigma_zz.error, bulk)));
  a.h = {a.sigma_zz_fit.root(0), a.sigma_zz_fit.sigma_root(0)};
  const double weight = run.g * std::cos(radians(a.theta_deg));
  a.expected_slope = -a.rho_bulk.value * weight;
  const double ratio = a.sigma_zz_fit.b / a.expected_slope;
  const double rel_b = a.sigma_zz_fit.sigma_b / a.sigma_zz_fit.b, rel_rho = a.rho_bulk.error / a.rho_bulk.value;
  a.slope_ratio = {ratio,
                   std::abs(ratio) * std::sqrt(rel_b * rel_b + (std::isfinite(rel_rho) ? rel_rho * rel_rho : 0))};
}

// sigma_zz(z) = g cos(theta) * integral from z to the top of rho: midpoint sum from the top bin down.
void analyze_cauchy(RunAnalysis& a, const RunData& run, const std::vector<std::size_t>& bulk) {
  const double weight = run.g * std::cos(radians(a.theta_deg));
  const std::size_t bins = a.height.size();
  a.cauchy_sigma_zz.assign(bins, nan);
  double above = 0;
  for (std::size_t i = bins; i-- > 0;) {
    const double rho = std::isfinite(a.rho.mean[i]) ? a.rho.mean[i] : 0;
    a.cauchy_sigma_zz[i] = weight * (above + 0.5 * rho) * run.bin_width;
    above += rho;
  }
  double max_dev = 0, squares = 0;
  for (std::size_t i : bulk) {
    const double dev = (a.sigma_zz.mean[i] - a.cauchy_sigma_zz[i]) / a.cauchy_sigma_zz[i];
    max_dev = std::max(max_dev, std::abs(dev));
    squares += dev * dev;
  }
  a.cauchy_max_rel_dev = max_dev;
  a.cauchy_rms_rel_dev = std::sqrt(squares / bulk.size());
}

// Bagnold: A_Bag = gamma_dot / sqrt(sigma_xz), the definition of the paper's Fig. 18 caption and the
// one its velocity profile (Eq. for v_x(z)) follows from. The paper's constitutive equation writes
// sigma_xz = A^2 gamma_dot^2, i.e. A = sqrt(sigma_xz) / gamma_dot, which contradicts both: we use
// gamma_dot = A sqrt(sigma_xz), so sigma_xz = gamma_dot^2 / A^2.
void analyze_bagnold(RunAnalysis& a, const RunData& run, const std::vector<std::size_t>& bulk) {
  std::vector<double> root_sxz, rate, rate_err;
  for (std::size_t i : bulk) {
    if (!(a.sigma_xz.mean[i] > 0)) continue;
    root_sxz.push_back(std::sqrt(a.sigma_xz.mean[i]));
    rate.push_back(a.shear_rate.mean[i]);
    rate_err.push_back(a.shear_rate.error[i]);
  }
  if (root_sxz.size() < bulk.size())
    a.notes.push_back(std::to_string(bulk.size() - root_sxz.size()) +
                      " bulk bins with sigma_xz <= 0 left out of the Bagnold fit (sign convention?)");
  try {
    a.bagnold_fit = fit::fit_through_origin(root_sxz, rate, weights_or_none(rate_err));
    a.A_bagnold = {a.bagnold_fit.b, a.bagnold_fit.sigma_b};
  } catch (const std::invalid_argument& e) {
    a.unavailable.push_back(std::string("A_Bag from gamma_dot = A sqrt(sigma_xz): ") + e.what());
  }

  // v_x = v0 + c [1 - ((h - z)/h)^(3/2)], linear in v0 and c at the fitted h.
  const double h = a.h.value;
  std::vector<double> shape, vx, vx_err;
  for (std::size_t i : bulk) {
    if (!(a.height[i] < h)) continue;
    shape.push_back(1.0 - std::pow((h - a.height[i]) / h, 1.5));
    vx.push_back(a.vx.mean[i]);
    vx_err.push_back(a.vx.error[i]);
  }
  try {
    a.velocity_fit = fit::fit_line(shape, vx, weights_or_none(vx_err));
    const double scale =
        std::pow(h, 1.5) * (2.0 / 3.0) * std::sqrt(a.rho_bulk.value * run.g * std::sin(radians(a.theta_deg)));
    const double A = a.velocity_fit.b / scale;
    // First order, treating the errors of c, h and rho as independent.
    const double rel_c = a.velocity_fit.sigma_b / a.velocity_fit.b, rel_h = 1.5 * a.h.error / h,
                 rel_rho = 0.5 * a.rho_bulk.error / a.rho_bulk.value;
    double rel2 = rel_c * rel_c;
    for (double r : {rel_h, rel_rho})
      if (std::isfinite(r)) rel2 += r * r;
    a.A_velocity = {A, std::abs(A) * std::sqrt(rel2)};
  } catch (const std::invalid_argument& e) {
    a.unavailable.push_back(std::string("A_Bag from the velocity profile: ") + e.what());
  }
}

void analyze_normal_stresses(RunAnalysis& a, const std::vector<const ProfileWindow*>& windows,
                             const std::vector<std::size_t>& bulk) {
  a.shear_ratio = bulk_mean(
      windows, bulk, [](const ProfileWindow& w, std::size_t i) { return symmetric_xz(w.stress[i]) / w.stress[i][ZZ]; });
  a.chi = bulk_mean(windows, bulk, [](const ProfileWindow& w, std::size_t i) {
    return (w.stress[i][ZZ] - w.stress[i][XX]) / w.stress[i][ZZ];
  });
  if (a.dimension == 3) {
    a.syy_over_szz = bulk_mean(windows, bulk,
                               [](const ProfileWindow& w, std::size_t i) { return w.stress[i][YY] / w.stress[i][ZZ]; });
    a.syy_over_sxx = bulk_mean(windows, bulk,
                               [](const ProfileWindow& w, std::size_t i) { return w.stress[i][YY] / w.stress[i][XX]; });
  } else {
    a.unavailable.push_back("sigma_yy ratios: a 2D run has no y direction");
  }
  auto share = [&](Component c) {
    return bulk_mean(windows, bulk, [c](const ProfileWindow& w, std::size_t i) {
      if (c == XZ) return symmetric_xz(w.stress_kinetic[i]) / symmetric_xz(w.stress[i]);
      return w.stress_kinetic[i][c] / w.stress[i][c];
    });
  };
  a.kinetic_share_xz = share(XZ);
  a.kinetic_share_zz = share(ZZ);
  a.kinetic_share_xx = share(XX);
}

void analyze_stress_angle(RunAnalysis& a, const std::vector<const ProfileWindow*>& windows) {
  const std::size_t bins = a.height.size();
  const Profile per_window = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) {
    return degrees(mohr_stress_angle(w.stress[i][XX], w.stress[i][ZZ], symmetric_xz(w.stress[i])));
  });
  a.stress_angle_deg.error = per_window.error;
  a.stress_angle_deg.mean.resize(bins);
  for (std::size_t i = 0; i < bins; ++i)  // the angle of the mean stress: less biased by noise than the mean angle
    a.stress_angle_deg.mean[i] = degrees(mohr_stress_angle(a.sigma_xx.mean[i], a.sigma_zz.mean[i], a.sigma_xz.mean[i]));
  a.stress_angle_fluid_deg = degrees(std::asin(a.tan_theta));

  std::vector<double> depth, angle, error;
  for (std::size_t i = 0; i < bins; ++i) {
    if (!(a.height[i] >= 0 && a.height[i] <= a.h.value) || !std::isfinite(a.stress_angle_deg.mean[i])) continue;
    depth.push_back(a.h.value - a.height[i]);
    angle.push_back(a.stress_angle_deg.mean[i]);
    error.push_back(a.stress_angle_deg.error[i]);
  }
  try {
    a.stress_angle_fit = fit::fit_exponential_approach(depth, angle, weights_or_none(error));
    a.stress_angle_surface_deg = {a.stress_angle_fit.y0, a.stress_angle_fit.sigma_y0};
    a.stress_angle_bulk_deg = {a.stress_angle_fit.y_inf, a.stress_angle_fit.sigma_y_inf};
    a.stress_angle_delta = {a.stress_angle_fit.delta, a.stress_angle_fit.sigma_delta};
    if (a.stress_angle_fit.delta_at_scan_edge)
      a.notes.push_back("stress-angle fit: delta at the end of the scanned range, not determined by the data");
  } catch (const std::invalid_argument& e) {
    a.unavailable.push_back(std::string("stress-angle fit: ") + e.what());
  }
}

void analyze_stress(RunAnalysis& a, const RunData& run, const std::vector<const ProfileWindow*>& windows,
                    const AnalysisOptions& options) {
  const std::size_t bins = a.height.size();
  a.sigma_xx = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.stress[i][XX]; });
  a.sigma_yy = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.stress[i][YY]; });
  a.sigma_zz = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.stress[i][ZZ]; });
  a.sigma_xz =
      profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return symmetric_xz(w.stress[i]); });

  // The 15% margin refers to h once h is known: refit in the interval it gives.
  std::vector<std::size_t> bulk = bulk_bins(a, run.name);
  analyze_effective_height(a, run, bulk);
  if (std::isfinite(a.h.value) && a.h.value > 0) {
    choose_bulk(a, options, run.grain_diameter, a.h.value);
    bulk = bulk_bins(a, run.name);
    a.bulk_bins = static_cast<int>(bulk.size());
    a.phi_bulk = bulk_mean(windows, bulk, [](const ProfileWindow& w, std::size_t i) { return w.phi[i]; });
    a.rho_bulk = bulk_mean(windows, bulk, [](const ProfileWindow& w, std::size_t i) { return w.rho[i]; });
    analyze_effective_height(a, run, bulk);
  }
  if (!(std::isfinite(a.h.value) && a.h.value > 0)) {
    a.unavailable.push_back(
        "h: sigma_zz does not decrease with height in the bulk; Bagnold and stress-angle fits skipped");
    analyze_cauchy(a, run, bulk);
    analyze_normal_stresses(a, windows, bulk);
    return;
  }
  analyze_cauchy(a, run, bulk);
  analyze_normal_stresses(a, windows, bulk);
  analyze_bagnold(a, run, bulk);
  analyze_stress_angle(a, windows);
}

// msd = a + b (t - msd_t0) over the later part of the series; D = b / 2.
void analyze_diffusion(RunAnalysis& a, const TimeSeries& ts, const AnalysisOptions& options) {
  if (!std::isfinite(ts.msd_t0)) {
    a.unavailable.push_back("D_z, D_y: the run has no MSD reference time (msd_t0)");
    return;
  }
  auto fit_msd = [&](const std::vector<double>& msd, fit::LinearFit& fit, Value& D, const char* what) {
    std::vector<std::size_t> valid;
    for (std::size_t i = 0; i < msd.size() && i < ts.time.size(); ++i)
      if (std::isfinite(msd[i]) && ts.time[i] >= ts.msd_t0) valid.push_back(i);
    const auto first = static_cast<std::size_t>(std::floor(options.msd_fit_start * valid.size()));
    std::vector<double> t, m;
    for (std::size_t k = first; k < valid.size(); ++k) {
      t.push_back(ts.time[valid[k]] - ts.msd_t0);
      m.push_back(msd[valid[k]]);
    }
    try {
      fit = fit::fit_line(t, m);
      D = {fit.b / 2, fit.sigma_b / 2};
      a.msd_fit_from = t.front() + ts.msd_t0;
    } catch (const std::invalid_argument& e) {
      a.unavailable.push_back(std::string(what) + ": " + e.what());
    }
  };
  fit_msd(ts.msd_z, a.msd_z_fit, a.D_z, "D_z");
  if (a.dimension == 3) fit_msd(ts.msd_y, a.msd_y_fit, a.D_y, "D_y");
  a.notes.push_back("MSD fits are unweighted; successive MSD points are correlated, so the D errors are lower bounds");
}

// <v^2>^(1/2): sqrt(sum rho vx^2 / sum rho) over the bins whose lower edge is at or above base_top
// (a bin straddling the base would weigh base mass with the moving grains' velocity).
void analyze_velocity_scale(RunAnalysis& a, const RunData& run, const std::vector<const ProfileWindow*>& windows) {
  std::vector<double> per_window;
  for (const ProfileWindow* w : windows) {
    double mass = 0, sum = 0;
    for (std::size_t i = 0; i < a.height.size(); ++i) {
      if (a.height[i] - 0.5 * run.bin_width < -1e-9 || !std::isfinite(w->rho[i]) || !std::isfinite(w->vx[i])) continue;
      mass += w->rho[i];
      sum += w->rho[i] * w->vx[i] * w->vx[i];
    }
    per_window.push_back(mass > 0 ? std::sqrt(sum / mass) : nan);
  }
  a.v_rms = to_value(fit::block_average(per_window));
}

}  // namespace

// Mohr circle in the (sigma, tau) plane: A = (szz, sxz), B = (sxx, -sxz) span a diameter, centre
// O = (c, 0) with c = (sxx + szz)/2, radius R = sqrt(((szz - sxx)/2)^2 + sxz^2).
// C is the point whose tangent passes through the origin P = (0, 0). At a tangent point the radius OC
// is perpendicular to the tangent PC, so the triangle P-O-C has a right angle at C: with beta the
// angle at P between PO (the sigma axis) and PC, sin(beta) = R / c (beta is the Mohr-Coulomb friction
// angle of the circle; it exists for R < c). The angle at O between OP (pointing to -sigma) and OC is
// 90 deg - beta, so, measured counterclockwise from the +sigma axis and taking C in the upper half
// plane (tau > 0, the side of A for sxz > 0), C lies at psi_C = 180 - (90 - beta) = 90 deg + asin(R/c).
// A lies at psi_A = atan2(sxz, (szz - sxx)/2). 2 phi = angle COA = psi_C - psi_A.
// Limits: sxx = szz puts A at the top (psi_A = 90 deg) and R = sxz, c = szz, so 2 phi = asin(sxz/szz)
// = asin(tan theta) (the paper's fluid-like limit); A = C gives 0 (incipient yield). 2 phi < 0 when A
// lies beyond C (sxx well above szz), where the line from the origin through A cuts the circle again.
double mohr_stress_angle(double sigma_xx, double sigma_zz, double sigma_xz) {
  const double c = 0.5 * (sigma_xx + sigma_zz);
  const double half_diff = 0.5 * (sigma_zz - sigma_xx);
  const double R = std::hypot(half_diff, sigma_xz);
  if (!(c > 0) || !(R < c)) return nan;
  const double psi_c = 0.5 * pi + std::asin(R / c);
  const double psi_a = std::atan2(sigma_xz, half_diff);
  return psi_c - psi_a;
}

namespace {
// The power balance over the windows used, in 10 blocks (analysis/EnergyBalance.hpp).
void analyze_budget(RunAnalysis& a, const TimeSeries& s, const std::vector<const ProfileWindow*>& windows) {
  if (s.budget.empty()) return;
  try {
    a.budget = power_balance(s.budget, windows.front()->t_start, windows.back()->t_end, 10);
    a.has_budget = true;
  } catch (const std::invalid_argument& e) {
    a.unavailable.push_back(std::string("energy budget: ") + e.what());
  }
}
}  // namespace

RunAnalysis analyze_run(const RunData& run, const AnalysisOptions& options) {
  check_shapes(run);
  RunAnalysis a;
  a.name = run.name;
  a.dimension = run.dimension;
  a.pile_H = run.pile_H;
  const std::vector<const ProfileWindow*> windows = select_windows(run, options, a);
  double theta = 0;
  for (const ProfileWindow* w : windows) theta += w->theta_deg;
  a.theta_deg = theta / windows.size();
  a.tan_theta = std::tan(radians(a.theta_deg));

  const std::size_t bins = run.z.size();
  for (double z : run.z) a.height.push_back(z - run.base_top);
  a.phi = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.phi[i]; });
  a.rho = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.rho[i]; });
  a.vx = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.vx[i]; });
  a.shear_rate = profile_of(windows, bins, [](const ProfileWindow& w, std::size_t i) { return w.shear_rate[i]; });
  if (windows.size() < 2) a.notes.push_back("a single profile window: no block-average errors");

  find_surface_and_bulk(a, run, options);
  const std::vector<std::size_t> bulk = bulk_bins(a, run.name);
  a.bulk_bins = static_cast<int>(bulk.size());
  a.phi_bulk = bulk_mean(windows, bulk, [](const ProfileWindow& w, std::size_t i) { return w.phi[i]; });
  a.rho_bulk = bulk_mean(windows, bulk, [](const ProfileWindow& w, std::size_t i) { return w.rho[i]; });
  analyze_velocity_scale(a, run, windows);

  if (run.has_stress) {
    analyze_stress(a, run, windows, options);
  } else {
    a.unavailable.push_back(
        "stress results (h, Cauchy checks, sigma_xz/sigma_zz, A_Bag, chi, sigma_yy ratios, stress angle, kinetic "
        "share): the run did not sample the stress (stress = 0)");
  }
  analyze_diffusion(a, run.series, options);
  analyze_budget(a, run.series, windows);
  return a;
}

// ------------------------------------------------------------------ several runs

std::vector<VelocityScaling> velocity_scaling(const std::vector<RunPoint>& points) {
  std::vector<VelocityScaling> groups;
  std::vector<bool> taken(points.size(), false);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (taken[i] || !std::isfinite(points[i].theta_deg)) continue;
    VelocityScaling g;
    g.theta_deg = points[i].theta_deg;
    std::set<double> heights;
    std::vector<double> H, v, err;
    for (std::size_t j = i; j < points.size(); ++j) {
      if (taken[j] || std::abs(points[j].theta_deg - g.theta_deg) > 1e-6) continue;
      taken[j] = true;
      if (!(points[j].pile_H > 0 && points[j].v_rms.value > 0)) continue;
      g.runs.push_back(static_cast<int>(j));
      heights.insert(points[j].pile_H);
      H.push_back(points[j].pile_H);
      v.push_back(points[j].v_rms.value);
      err.push_back(points[j].v_rms.error);
    }
    if (heights.size() < 2) continue;
    // Weighted by the block errors when every run has one (with two runs the line is exact and
    // the error of alpha is the propagated one).
    g.fit = fit::fit_power_law(H, v, weights_or_none(err));
    groups.push_back(std::move(g));
  }
  return groups;
}

double paper_phi_max(int dimension) { return dimension == 2 ? 0.815 : 0.590; }

PackingVsTilt packing_vs_tilt(const std::vector<RunPoint>& points, double phi_max, double theta_r_given) {
  std::vector<double> theta, phi, err;
  std::set<double> tilts;
  std::set<int> dimensions;
  for (const RunPoint& p : points) {
    if (!std::isfinite(p.theta_deg) || !std::isfinite(p.phi_bulk.value)) continue;
    theta.push_back(p.theta_deg);
    phi.push_back(p.phi_bulk.value);
    err.push_back(p.phi_bulk.error);
    tilts.insert(p.theta_deg);
    dimensions.insert(p.dimension);
  }
  if (dimensions.size() > 1) throw AnalysisError("phi(theta): the runs mix 2D and 3D");
  if (tilts.size() < 2) throw AnalysisError("phi(theta): fewer than two distinct tilts");
  PackingVsTilt r;
  r.line = fit::fit_line(theta, phi, weights_or_none(err));
  r.phi_max = std::isfinite(phi_max) ? phi_max : paper_phi_max(*dimensions.begin());
  r.theta_r = {r.line.root(r.phi_max), r.line.sigma_root(r.phi_max)};
  r.theta_r_given = theta_r_given;
  if (std::isfinite(theta_r_given)) r.phi_at_theta_r_given = {r.line.at(theta_r_given), r.line.sigma_at(theta_r_given)};
  return r;
}

}  // namespace bagnold::analysis
