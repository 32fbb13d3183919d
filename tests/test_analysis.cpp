// Host-only tests of the run analysis: the fits on synthetic data (exact without noise, within
// about three reported standard errors with seeded noise), the Mohr stress angle's limits, a
// synthetic Bagnold flow analysed back into the parameters it was built from, the multi-run
// fits, and `analyze_command` end to end on run.h5 files written with the h5 helpers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/Analysis.hpp"
#include "commands/AnalyzeCommand.hpp"
#include "analysis/Fits.hpp"
#include "io/Hdf5.hpp"

namespace bagnold::test {

namespace {

namespace fs = std::filesystem;
using analysis::RunData;
constexpr double pi = 3.14159265358979323846;
double rad(double deg) { return deg * pi / 180; }
double deg(double rad) { return rad * 180 / pi; }

// |value - truth| within n_sigma reported errors, and the error itself finite and positive.
void expect_within(double value, double error, double truth, const char* what, double n_sigma = 3) {
  ASSERT_TRUE(std::isfinite(error) && error > 0) << what << ": error " << error;
  EXPECT_LE(std::abs(value - truth), n_sigma * error)
      << what << " = " << value << " +- " << error << ", truth " << truth;
}

std::vector<double> linspace(double a, double b, int n) {
  std::vector<double> v(n);
  for (int i = 0; i < n; ++i) v[i] = a + (b - a) * i / (n - 1);
  return v;
}

}  // namespace

// ------------------------------------------------------------------ Fits

TEST(Fits, LineIsExactWithoutNoise) {
  const auto x = linspace(-3, 7, 20);
  std::vector<double> y;
  for (double xi : x) y.push_back(1.25 - 0.75 * xi);
  const fit::LinearFit f = fit::fit_line(x, y);
  EXPECT_NEAR(f.a, 1.25, 1e-12);
  EXPECT_NEAR(f.b, -0.75, 1e-12);
  EXPECT_NEAR(f.chi2, 0.0, 1e-20);
  EXPECT_NEAR(f.r2, 1.0, 1e-12);
  EXPECT_NEAR(f.root(0.5), 1.0, 1e-12);
}

TEST(Fits, LineWithSeededNoiseIsWithinItsErrors) {
  std::mt19937 rng(12345);
  std::normal_distribution<double> noise(0.0, 1.0);
  const auto x = linspace(0, 10, 200);
  const double sigma = 0.2;
  std::vector<double> y, s(x.size(), sigma);
  for (double xi : x) y.push_back(2.0 + 0.5 * xi + sigma * noise(rng));
  const fit::LinearFit w = fit::fit_line(x, y, s);
  expect_within(w.a, w.sigma_a, 2.0, "a (weighted)");
  expect_within(w.b, w.sigma_b, 0.5, "b (weighted)");
  // The weighted slope error is sigma / sqrt(sum (x - mean x)^2): the errors are not inflated.
  double sxx = 0;
  for (double xi : x) sxx += (xi - 5.0) * (xi - 5.0);
  EXPECT_NEAR(w.sigma_b, sigma / std::sqrt(sxx), 1e-9);
  EXPECT_GT(w.reduced_chi2(), 0.7);
  EXPECT_LT(w.reduced_chi2(), 1.3);
  const fit::LinearFit u = fit::fit_line(x, y);
  expect_within(u.a, u.sigma_a, 2.0, "a (unweighted)");
  expect_within(u.b, u.sigma_b, 0.5, "b (unweighted)");
  EXPECT_NEAR(u.sigma_b / w.sigma_b, 1.0, 0.2) << "residual-scaled error close to the true one";
}

TEST(Fits, ThroughOriginExactAndWithNoise) {
  const auto x = linspace(0.5, 5, 30);
  std::vector<double> y, noisy, s(x.size(), 0.05);
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  for (double xi : x) {
    y.push_back(1.7 * xi);
    noisy.push_back(1.7 * xi + noise(rng));
  }
  EXPECT_NEAR(fit::fit_through_origin(x, y).b, 1.7, 1e-12);
  const fit::ProportionalFit f = fit::fit_through_origin(x, noisy, s);
  expect_within(f.b, f.sigma_b, 1.7, "b");
}

TEST(Fits, PowerLawRecoversExponent) {
  const std::vector<double> H = {10, 20, 40, 80, 160};
  std::vector<double> v, noisy, err;
  std::mt19937 rng(99);
  std::normal_distribution<double> noise(0.0, 0.02);
  for (double h : H) {
    v.push_back(0.3 * std::pow(h, 1.5));
    noisy.push_back(v.back() * (1 + noise(rng)));
    err.push_back(0.02 * v.back());
  }
  const fit::PowerLawFit exact = fit::fit_power_law(H, v);
  EXPECT_NEAR(exact.alpha, 1.5, 1e-12);
  EXPECT_NEAR(exact.c, 0.3, 1e-12);
  const fit::PowerLawFit f = fit::fit_power_law(H, noisy, err);
  expect_within(f.alpha, f.sigma_alpha, 1.5, "alpha");
}

TEST(Fits, ExponentialApproachIsExactWithoutNoise) {
  const auto s = linspace(0, 20, 41);
  std::vector<double> y;
  for (double si : s) y.push_back(30 + (5 - 30) * std::exp(-si / 1.7));
  const fit::ExponentialApproachFit f = fit::fit_exponential_approach(s, y);
  EXPECT_NEAR(f.y_inf, 30, 1e-6);
  EXPECT_NEAR(f.y0, 5, 1e-6);
  EXPECT_NEAR(f.delta, 1.7, 1e-6);
  EXPECT_FALSE(f.delta_at_scan_edge);
}

TEST(Fits, ExponentialApproachWithSeededNoiseIsWithinItsErrors) {
  std::mt19937 rng(2024);
  std::normal_distribution<double> noise(0.0, 0.5);
  const auto s = linspace(0, 20, 81);
  std::vector<double> y, err(s.size(), 0.5);
  for (double si : s) y.push_back(22 + (8 - 22) * std::exp(-si / 2.0) + noise(rng));
  const fit::ExponentialApproachFit w = fit::fit_exponential_approach(s, y, err);
  expect_within(w.y_inf, w.sigma_y_inf, 22, "y_inf");
  expect_within(w.y0, w.sigma_y0, 8, "y0");
  expect_within(w.delta, w.sigma_delta, 2.0, "delta");
  const fit::ExponentialApproachFit u = fit::fit_exponential_approach(s, y);
  expect_within(u.delta, u.sigma_delta, 2.0, "delta (unweighted)");
}

TEST(Fits, BlockAverageMeanAndStandardError) {
  const fit::BlockStats b = fit::block_average({1, 2, NAN, 3, 4});
  EXPECT_EQ(b.blocks, 4);
  EXPECT_DOUBLE_EQ(b.mean, 2.5);
  EXPECT_NEAR(b.error, std::sqrt((2.25 + 0.25 + 0.25 + 2.25) / 3 / 4), 1e-15);
  EXPECT_TRUE(std::isnan(fit::block_average({5}).error)) << "one block has no error";
  const auto p = fit::block_average_profiles({{1, 10}, {3, 10}});
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[0].mean, 2);
  EXPECT_DOUBLE_EQ(p[0].error, 1);
  EXPECT_DOUBLE_EQ(p[1].error, 0);
}

TEST(Fits, TooFewPointsThrow) {
  EXPECT_THROW(fit::fit_line({1}, {2}), std::invalid_argument);
  EXPECT_THROW(fit::fit_exponential_approach({0, 1}, {1, 2}), std::invalid_argument);
}

// ------------------------------------------------------------------ Mohr angle

TEST(Analysis, MohrAngleFluidLikeIsArcsinTanTheta) {
  for (double theta : {20.0, 22.0, 24.0, 26.0}) {
    const double szz = 7.0;
    EXPECT_NEAR(analysis::mohr_stress_angle(szz, szz, szz * std::tan(rad(theta))), std::asin(std::tan(rad(theta))),
                1e-12)
        << theta;
  }
}

TEST(Analysis, MohrAngleAtIncipientYieldIsZero) {
  // Build the circle first (centre c, friction angle beta), then put A on its tangent point.
  for (double beta : {10.0, 20.0, 30.0}) {
    const double c = 5.0, R = c * std::sin(rad(beta));
    const double szz = c - R * std::sin(rad(beta)), sxz = R * std::cos(rad(beta)), sxx = 2 * c - szz;
    EXPECT_NEAR(analysis::mohr_stress_angle(sxx, szz, sxz), 0.0, 1e-12) << beta;
  }
}

TEST(Analysis, MohrAngleMatchesTheTangentConstruction) {
  // Independent geometry: C from the tangent condition (OC . PC = 0, P the origin), then angle COA.
  const double sxx = 3.0, szz = 4.0, sxz = 1.2;
  const double c = (sxx + szz) / 2, R = std::hypot((szz - sxx) / 2, sxz);
  const double cx = c - R * R / c, cy = R * std::sqrt(1 - R * R / (c * c));  // tangent point, upper half
  EXPECT_NEAR((cx - c) * cx + cy * cy, 0.0, 1e-12) << "OC perpendicular to PC";
  const double ax = szz - c, ay = sxz, ox = cx - c, oy = cy;
  const double angle = std::acos((ax * ox + ay * oy) / (R * R));
  EXPECT_NEAR(analysis::mohr_stress_angle(sxx, szz, sxz), angle, 1e-12);
  EXPECT_TRUE(std::isnan(analysis::mohr_stress_angle(-1.0, 1.0, 0.5))) << "circle around the origin: no tangent";
}

// ------------------------------------------------------------------ synthetic Bagnold flow

namespace {

struct FlowSpec {
  int dimension = 3;
  double theta = 24, h = 25, A = 0.5, phi = 0.56, v0 = 0.3;
  double angle_bulk = 22, angle_surface = 8, delta = 1.0;  // 2 phi(z), degrees
  double syy_ratio = 0.82, kinetic = 0.01;
  double base_top = 2, bin = 0.5, top = 40;
  int windows = 1, base_bins = 2;
  double noise = 0;  // relative, per field, bin and window
  unsigned seed = 1;
  bool stress = true;
  double D_z = 0.05, D_y = 0.03, msd_t0 = 10;
};

// sigma_xx giving the Mohr angle `target` (radians) with A = (szz, sxz): the angle falls from
// asin(sxz/szz) at sxx = szz to 0 at incipient yield, sxx = szz + 2 sxz^2 / szz.
double sxx_for_angle(double szz, double sxz, double target) {
  double lo = szz, hi = szz + 2 * sxz * sxz / szz;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (analysis::mohr_stress_angle(mid, szz, sxz) > target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double target_angle(const FlowSpec& s, double height) {
  return rad(s.angle_bulk + (s.angle_surface - s.angle_bulk) * std::exp(-(s.h - height) / s.delta));
}

double grain_density(int dimension) { return dimension == 3 ? 6 / pi : 4 / pi; }

// One window of a steady Bagnold flow: constant phi up to h, sigma_zz = rho g cos(theta) (h - z),
// sigma_xz = tan(theta) sigma_zz, sigma_xx from the prescribed 2 phi(z), gamma_dot = A sqrt(sigma_xz)
// and v_x its integral from v0 at the base. Below the base: frozen grains at rest.
analysis::ProfileWindow flow_window(const FlowSpec& s, const std::vector<double>& z, std::mt19937& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  auto noisy = [&](double v) { return s.noise > 0 ? v * (1 + s.noise * normal(rng)) : v; };
  const double rho = s.phi * grain_density(s.dimension);
  const double sin_t = std::sin(rad(s.theta)), cos_t = std::cos(rad(s.theta));
  const double amplitude = s.A * std::pow(s.h, 1.5) * (2.0 / 3.0) * std::sqrt(rho * sin_t);
  analysis::ProfileWindow w;
  w.t_start = 100, w.t_end = 200, w.theta_deg = s.theta;
  for (double zi : z) {
    const double height = zi - s.base_top;
    const bool pile = height < s.h, base = height < 0;
    const double depth = std::max(s.h - height, 0.0);
    w.phi.push_back(pile ? noisy(base ? 0.6 : s.phi) : 0);
    w.rho.push_back(pile ? noisy((base ? 0.6 : s.phi) * grain_density(s.dimension)) : 0);
    const double szz = rho * cos_t * depth, sxz = rho * sin_t * depth;
    w.vx.push_back(base || !pile ? (base ? 0 : s.v0 + amplitude)
                                 : noisy(s.v0 + amplitude * (1 - std::pow(depth / s.h, 1.5))));
    w.shear_rate.push_back(base || !pile ? 0 : noisy(s.A * std::sqrt(sxz)));
    if (!s.stress) continue;
    analysis::Tensor t{};
    if (pile) {
      const double sxx = sxx_for_angle(szz, sxz, target_angle(s, std::max(height, 0.0)));
      t[0] = noisy(sxx);
      t[4] = s.dimension == 3 ? noisy(s.syy_ratio * szz) : 0;
      t[8] = noisy(szz);
      t[2] = -noisy(sxz);  // run.h5's sign: r_a F_b, negative xz for flow down +x
      t[6] = t[2];
    }
    analysis::Tensor k{};
    for (int c = 0; c < 9; ++c) k[c] = s.kinetic * t[c];
    w.stress.push_back(t);
    w.stress_kinetic.push_back(k);
  }
  return w;
}

RunData synthetic_flow(const FlowSpec& s) {
  RunData run;
  run.name = "synthetic";
  run.dimension = s.dimension;
  run.base_top = s.base_top;
  run.pile_H = s.h;
  run.has_stress = s.stress;
  run.bin_width = s.bin;
  for (int k = -s.base_bins; (k + 0.5) * s.bin < s.top; ++k) run.z.push_back(s.base_top + (k + 0.5) * s.bin);
  std::mt19937 rng(s.seed);
  for (int k = 0; k < s.windows; ++k) {
    run.windows.push_back(flow_window(s, run.z, rng));
    run.windows.back().t_start = 100 + 100 * k;
    run.windows.back().t_end = 200 + 100 * k;
  }
  // A transient window before the steady time, at another tilt: must be left out.
  analysis::ProfileWindow transient = run.windows.front();
  transient.t_start = 0, transient.t_end = 100, transient.theta_deg = 30;
  for (double& v : transient.phi) v *= 0.5;
  run.windows.insert(run.windows.begin(), transient);
  run.steady_time = 100;
  for (int i = 0; i <= 100; ++i) {
    const double t = 2.0 * i;
    run.series.time.push_back(t);
    run.series.ke_trans.push_back(1000 + i);
    run.series.ke_rot.push_back(10);
    run.series.theta_deg.push_back(s.theta);
    run.series.msd_z.push_back(t < s.msd_t0 ? NAN : 0.1 + 2 * s.D_z * (t - s.msd_t0));
    run.series.msd_y.push_back(t < s.msd_t0 ? NAN : 0.2 + 2 * s.D_y * (t - s.msd_t0));
  }
  run.series.msd_t0 = s.msd_t0;
  return run;
}

// The mean of chi over the bulk bins, from the flow's construction.
double expected_chi(const FlowSpec& s, double lo, double hi) {
  const double rho = s.phi * grain_density(s.dimension);
  double sum = 0;
  int n = 0;
  for (int k = 0; (k + 0.5) * s.bin < s.top; ++k) {
    const double height = (k + 0.5) * s.bin;
    if (height < lo || height > hi) continue;
    const double szz = rho * std::cos(rad(s.theta)) * (s.h - height), sxz = szz * std::tan(rad(s.theta));
    sum += (szz - sxx_for_angle(szz, sxz, target_angle(s, height))) / szz;
    ++n;
  }
  return sum / n;
}

}  // namespace

TEST(Analysis, ExactBagnoldFlowIsRecovered) {
  const FlowSpec spec;
  const analysis::RunAnalysis a = analysis::analyze_run(synthetic_flow(spec));
  EXPECT_EQ(a.windows_used, std::vector<int>{1}) << "the transient window is left out";
  EXPECT_NEAR(a.theta_deg, spec.theta, 1e-12);
  EXPECT_NEAR(a.surface_height, spec.h, 1e-9);
  const double margin = std::max(3.0, 0.15 * spec.h);
  EXPECT_NEAR(a.bulk_lo, margin, 1e-9);
  EXPECT_NEAR(a.bulk_hi, spec.h - margin, 1e-9);
  EXPECT_NEAR(a.phi_bulk.value, spec.phi, 1e-12);
  EXPECT_NEAR(a.h.value, spec.h, 1e-9);
  EXPECT_NEAR(a.slope_ratio.value, 1.0, 1e-9);
  EXPECT_LT(a.cauchy_max_rel_dev, 1e-9);
  EXPECT_NEAR(a.shear_ratio.value, std::tan(rad(spec.theta)), 1e-12);
  EXPECT_NEAR(a.A_bagnold.value, spec.A, 1e-9);
  EXPECT_NEAR(a.A_velocity.value, spec.A, 1e-9);
  EXPECT_NEAR(a.velocity_fit.a, spec.v0, 1e-9);
  EXPECT_NEAR(a.chi.value, expected_chi(spec, a.bulk_lo, a.bulk_hi), 1e-9);
  EXPECT_NEAR(a.syy_over_szz.value, spec.syy_ratio, 1e-12);
  EXPECT_NEAR(a.stress_angle_bulk_deg.value, spec.angle_bulk, 1e-5);
  EXPECT_NEAR(a.stress_angle_surface_deg.value, spec.angle_surface, 1e-5);
  EXPECT_NEAR(a.stress_angle_delta.value, spec.delta, 1e-5);
  EXPECT_NEAR(a.stress_angle_fluid_deg, deg(std::asin(std::tan(rad(spec.theta)))), 1e-12);
  EXPECT_NEAR(a.kinetic_share_xz.value, spec.kinetic, 1e-12);
  EXPECT_NEAR(a.kinetic_share_zz.value, spec.kinetic, 1e-12);
  EXPECT_NEAR(a.D_z.value, spec.D_z, 1e-12);
  EXPECT_NEAR(a.D_y.value, spec.D_y, 1e-12);
  EXPECT_TRUE(a.unavailable.empty()) << a.unavailable.front();
}

TEST(Analysis, NoisyBagnoldFlowIsRecoveredWithinErrors) {
  FlowSpec spec;
  spec.windows = 8;
  spec.noise = 0.01;
  spec.seed = 4242;
  const analysis::RunAnalysis a = analysis::analyze_run(synthetic_flow(spec));
  EXPECT_EQ(a.windows_used.size(), 8u);
  expect_within(a.phi_bulk.value, a.phi_bulk.error, spec.phi, "phi_bulk");
  expect_within(a.h.value, a.h.error, spec.h, "h");
  expect_within(a.slope_ratio.value, a.slope_ratio.error, 1.0, "slope ratio");
  expect_within(a.shear_ratio.value, a.shear_ratio.error, std::tan(rad(spec.theta)), "sigma_xz / sigma_zz");
  expect_within(a.A_bagnold.value, a.A_bagnold.error, spec.A, "A_Bag (rheology)");
  expect_within(a.A_velocity.value, a.A_velocity.error, spec.A, "A_Bag (velocity)");
  expect_within(a.chi.value, a.chi.error, expected_chi(spec, a.bulk_lo, a.bulk_hi), "chi");
  expect_within(a.syy_over_szz.value, a.syy_over_szz.error, spec.syy_ratio, "syy / szz");
  expect_within(a.stress_angle_bulk_deg.value, a.stress_angle_bulk_deg.error, spec.angle_bulk, "2 phi bulk");
  expect_within(a.stress_angle_surface_deg.value, a.stress_angle_surface_deg.error, spec.angle_surface,
                "2 phi surface");
  expect_within(a.stress_angle_delta.value, a.stress_angle_delta.error, spec.delta, "delta");
  EXPECT_LT(a.cauchy_rms_rel_dev, 0.01);
}

TEST(Analysis, RunWithoutStressGetsProfilesOnly) {
  FlowSpec spec;
  spec.stress = false;
  const analysis::RunAnalysis a = analysis::analyze_run(synthetic_flow(spec));
  EXPECT_NEAR(a.phi_bulk.value, spec.phi, 1e-12);
  EXPECT_TRUE(std::isnan(a.h.value));
  ASSERT_FALSE(a.unavailable.empty());
  EXPECT_NE(a.unavailable.front().find("stress = 0"), std::string::npos) << a.unavailable.front();
}

TEST(Analysis, BulkIntervalOptionsOverride) {
  analysis::AnalysisOptions options;
  options.bulk_lo = 6;
  options.bulk_hi = 12;
  const analysis::RunAnalysis a = analysis::analyze_run(synthetic_flow(FlowSpec{}), options);
  EXPECT_EQ(a.bulk_lo, 6);
  EXPECT_EQ(a.bulk_hi, 12);
  EXPECT_TRUE(a.bulk_from_options);
  EXPECT_EQ(a.bulk_bins, 12);
}

TEST(Analysis, VelocityExponentAndReposeAngleAreRecovered) {
  std::mt19937 rng(31);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<analysis::RunPoint> exact, noisy;
  for (double theta : {22.0, 24.0})
    for (double H : {10.0, 20.0, 40.0, 80.0}) {
      const double v = (theta - 19) * 0.05 * std::pow(H, 1.5), phi = 0.590 - 0.006 * (theta - 19.4);
      exact.push_back({"r", 3, theta, H, {v, NAN}, {phi, NAN}});
      noisy.push_back({"r", 3, theta, H, {v * (1 + noise(rng)), 0.01 * v}, {phi + 0.001 * noise(rng) / 0.01, 0.001}});
    }
  const auto groups = analysis::velocity_scaling(exact);
  ASSERT_EQ(groups.size(), 2u);
  for (const auto& g : groups) {
    EXPECT_EQ(g.runs.size(), 4u);
    EXPECT_NEAR(g.fit.alpha, 1.5, 1e-12);
  }
  for (const auto& g : analysis::velocity_scaling(noisy)) expect_within(g.fit.alpha, g.fit.sigma_alpha, 1.5, "alpha");

  const analysis::PackingVsTilt p = analysis::packing_vs_tilt(exact, NAN, 19.4);
  EXPECT_EQ(p.phi_max, 0.590);
  EXPECT_NEAR(p.theta_r.value, 19.4, 1e-9);
  EXPECT_NEAR(p.phi_at_theta_r_given.value, 0.590, 1e-12);
  const analysis::PackingVsTilt q = analysis::packing_vs_tilt(noisy, 0.590);
  expect_within(q.theta_r.value, q.theta_r.error, 19.4, "theta_r");
  EXPECT_THROW(analysis::packing_vs_tilt({exact[0]}), analysis::AnalysisError);
}

// ------------------------------------------------------------------ analyze_command end to end

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("bagnold_analysis_" + std::to_string(getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::vector<double> tensor_data(const std::vector<analysis::Tensor>& t) {
  std::vector<double> flat;
  for (const auto& x : t) flat.insert(flat.end(), x.begin(), x.end());
  return flat;
}

// run.h5 in the layout of docs/output-format.md; `drop` names a window dataset to leave out.
void write_run_h5(const RunData& run, const fs::path& dir, const std::string& drop = "") {
  h5::Handle file = h5::create_file((dir / "run.h5").string());
  h5::write_attr(file, "format", std::string("bagnold-run"));
  h5::write_attr(file, "format_version", 1L);
  {
    h5::Handle scene = h5::create_group(file, "scene");
    h5::write_string(scene, "resolved_toml", "# synthetic\n");
    h5::write_attr(scene, "name", std::string("synthetic"));
    h5::write_attr(scene, "dimension", static_cast<long>(run.dimension));
    h5::write_attr(scene, "g", run.g);
    h5::write_attr(scene, "area", 100.0);
    h5::write_attr(scene, "grain_diameter", run.grain_diameter);
    h5::write_attr(scene, "grain_density", grain_density(run.dimension));
    h5::write_attr(scene, "base_top", run.base_top);
    h5::write_attr(scene, "moving_grains", 2500L);
    h5::write_attr(scene, "pile_H", run.pile_H);
  }
  {
    h5::Handle ts = h5::create_group(file, "timeseries");
    const auto& s = run.series;
    std::vector<double> step;
    for (std::size_t i = 0; i < s.time.size(); ++i) step.push_back(1000.0 * i);
    h5::write(ts, "step", step);
    h5::write(ts, "time", s.time);
    h5::write(ts, "ke_trans", s.ke_trans);
    h5::write(ts, "ke_rot", s.ke_rot);
    h5::write(ts, "theta", s.theta_deg);
    h5::write(ts, "msd_y", s.msd_y);
    h5::write(ts, "msd_z", s.msd_z);
    h5::write_attr(ts, "msd_t0", s.msd_t0);
  }
  h5::Handle profiles = h5::create_group(file, "profiles");
  const auto bins = static_cast<hsize_t>(run.z.size());
  h5::write_attr(profiles, "bin_width", run.bin_width);
  h5::write_attr(profiles, "z_lo", run.z.front() - run.bin_width / 2);
  h5::write_attr(profiles, "n_bins", static_cast<long>(bins));
  h5::write_attr(profiles, "method", std::string("bins"));
  h5::write_attr(profiles, "stress", run.has_stress ? 1L : 0L);
  h5::write(profiles, "z", run.z);
  for (std::size_t k = 0; k < run.windows.size(); ++k) {
    const auto& w = run.windows[k];
    char name[32];
    std::snprintf(name, sizeof name, "window_%04zu", k);
    h5::Handle g = h5::create_group(profiles, name);
    h5::write_attr(g, "t_start", w.t_start);
    h5::write_attr(g, "t_end", w.t_end);
    h5::write_attr(g, "samples", 100L);
    h5::write_attr(g, "theta", w.theta_deg);
    auto put = [&](const std::string& field, const std::vector<double>& v) {
      if (field != drop || k != 1) h5::write(g, field, v);
    };
    put("phi", w.phi);
    put("rho", w.rho);
    put("vx", w.vx);
    put("shear_rate", w.shear_rate);
    if (run.has_stress) {
      h5::write(g, "stress", tensor_data(w.stress), {bins, 3, 3});
      h5::write(g, "stress_kinetic", tensor_data(w.stress_kinetic), {bins, 3, 3});
    }
  }
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void expect_nonempty(const fs::path& p) {
  std::error_code ec;
  EXPECT_TRUE(fs::is_regular_file(p, ec) && fs::file_size(p, ec) > 0) << p << " missing or empty";
}

}  // namespace

TEST(Analysis, AnalyzeCommandWritesSummariesAndPlots) {
  const fs::path root = fresh_dir("command");
  std::vector<std::string> dirs;
  int index = 0;
  for (auto [theta, h] : {std::pair{24.0, 25.0}, std::pair{24.0, 35.0}, std::pair{22.0, 25.0}}) {
    FlowSpec spec;
    spec.theta = theta, spec.h = h, spec.windows = 4, spec.noise = 0.01, spec.seed = 10 + index;
    spec.phi = 0.59 - 0.006 * (theta - 19.4);
    const fs::path dir = root / ("run" + std::to_string(index++));
    fs::create_directories(dir);
    write_run_h5(synthetic_flow(spec), dir);
    dirs.push_back(dir.string());
  }
  FlowSpec profile_only;
  profile_only.stress = false;
  const fs::path bare = root / "no_stress";
  fs::create_directories(bare);
  write_run_h5(synthetic_flow(profile_only), bare);

  AnalyzeOptions options;
  options.run_dirs = dirs;
  options.out_dir = (root / "multi").string();
  ASSERT_EQ(analyze_command(options), 0);
  for (const std::string& d : dirs) {
    const fs::path a = fs::path(d) / "analysis";
    for (const char* f : {"summary.json", "summary.md", "phi.png", "vx.png", "shear_rate.png", "stress.png",
                          "bagnold.png", "stress_angle.png", "ke.png", "msd.png"})
      expect_nonempty(a / f);
    const std::string json = read_text(a / "summary.json");
    const auto parsed = nlohmann::json::parse(json);  // a valid JSON document
    EXPECT_TRUE(parsed.at("A_bag_rheology").at("value").is_number());
    EXPECT_TRUE(parsed.at("phi_bulk").at("error").is_number());
    EXPECT_EQ(json.find("nan"), std::string::npos) << "NaN must be written as null";
    EXPECT_EQ(json.find("inf"), std::string::npos);
  }
  for (const char* f : {"summary.json", "summary.md", "alpha.png", "phi_theta.png"})
    expect_nonempty(root / "multi" / f);
  EXPECT_TRUE(
      nlohmann::json::parse(read_text(root / "multi" / "summary.json")).at("packing_vs_tilt").contains("theta_r_deg"));

  AnalyzeOptions single;
  single.run_dirs = {bare.string()};
  ASSERT_EQ(analyze_command(single), 0);
  expect_nonempty(bare / "analysis" / "phi.png");
  EXPECT_FALSE(fs::exists(bare / "analysis" / "stress.png"));
  EXPECT_NE(read_text(bare / "analysis" / "summary.md").find("stress = 0"), std::string::npos);
  if (!HasFailure()) fs::remove_all(root);
}

TEST(Analysis, BrokenRunFileIsExitCodeTwoNamingTheFile) {
  const fs::path root = fresh_dir("broken");
  const fs::path good = root / "good", broken = root / "broken", missing = root / "missing";
  for (const fs::path& d : {good, broken, missing}) fs::create_directories(d);
  FlowSpec spec;
  spec.windows = 3;
  write_run_h5(synthetic_flow(spec), good);
  write_run_h5(synthetic_flow(spec), broken, "phi");

  AnalyzeOptions options;
  options.run_dirs = {good.string(), broken.string()};
  options.out_dir = (root / "multi").string();
  testing::internal::CaptureStderr();
  EXPECT_EQ(analyze_command(options), 2);
  std::string err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find((broken / "run.h5").string()), std::string::npos) << err;
  EXPECT_NE(err.find("window_0001"), std::string::npos) << err;
  EXPECT_NE(err.find("'phi'"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(good / "analysis")) << "nothing written when one run is broken";
  EXPECT_FALSE(fs::exists(root / "multi"));

  options.run_dirs = {missing.string()};
  testing::internal::CaptureStderr();
  EXPECT_EQ(analyze_command(options), 2);
  err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find((missing / "run.h5").string()), std::string::npos) << err;

  std::ofstream(broken / "run.h5") << "not hdf5";
  options.run_dirs = {broken.string()};
  testing::internal::CaptureStderr();
  EXPECT_EQ(analyze_command(options), 2);
  err = testing::internal::GetCapturedStderr();
  EXPECT_NE(err.find("not an HDF5 file"), std::string::npos) << err;
  if (!HasFailure()) fs::remove_all(root);
}

}  // namespace bagnold::test
