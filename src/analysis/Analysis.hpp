#pragma once
// Analysis of one chute-flow run (and of several) against Silbert et al. 2001: bulk packing,
// effective height, Cauchy balance, Bagnold rheology, normal-stress anomaly, Mohr stress angle,
// kinetic share of the stress, diffusion, velocity scaling, packing against tilt.
//
// Works on plain structs (RunData) so that tests build them directly; AnalyzeCommand fills them
// from run.h5 (layout: docs/output-format.md). Heights are measured from the top of the base
// (`base_top`), as the paper measures z from the bottom plate. Every profile window is one block
// of the block averages: errors are the standard errors of the window means.
#include <array>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/EnergyBalance.hpp"

#include "analysis/Fits.hpp"

namespace bagnold::analysis {

constexpr double not_a_number = std::numeric_limits<double>::quiet_NaN();

struct AnalysisError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

using Tensor = std::array<double, 9>;  // [alpha * 3 + beta], alpha, beta in x, y, z

struct ProfileWindow {
  double t_start = 0, t_end = 0, theta_deg = 0;
  std::vector<double> phi, rho, vx, shear_rate;  // one entry per bin
  std::vector<Tensor> stress, stress_kinetic;    // one per bin; empty without stress
};

struct TimeSeries {
  std::vector<double> time, ke_trans, ke_rot, theta_deg, msd_y, msd_z;
  double msd_t0 = not_a_number;
  std::vector<BudgetSample> budget;  // run.energy_budget's rows (empty without it)
};

struct RunData {
  std::string name;  // shown in tables and plots
  int dimension = 3;
  double g = 1, grain_diameter = 1, base_top = 0, pile_H = not_a_number;
  bool has_stress = false;
  double bin_width = 1;
  std::vector<double> z;  // bin centres (absolute z)
  std::vector<ProfileWindow> windows;
  TimeSeries series;
  double steady_time = not_a_number;  // from summary.txt when known: windows before it are transient
};

struct AnalysisOptions {
  // Bulk interval in heights above base_top; NaN: chosen from the profiles (see analyze_run).
  double bulk_lo = not_a_number, bulk_hi = not_a_number;
  // Windows starting before t_min are left out; NaN: steady_time when known, else every window.
  double t_min = not_a_number;
  double surface_fraction = 0.5;  // the surface is the highest z where phi > this * bulk phi
  double msd_fit_start = 0.5;     // the MSD fit uses the points after this fraction of the series
};

struct Value {
  double value = not_a_number, error = not_a_number;
};

struct Profile {
  std::vector<double> mean, error;  // per bin; error NaN with a single window
};

struct RunAnalysis {
  std::string name;
  int dimension = 3;
  double theta_deg = not_a_number, tan_theta = not_a_number, pile_H = not_a_number;
  std::vector<int> windows_used;
  bool has_budget = false;  // run.energy_budget: the power balance over the windows used
  PowerBalance budget;
  std::vector<std::string> notes;        // how windows and intervals were chosen, warnings
  std::vector<std::string> unavailable;  // results that could not be computed, with the reason

  std::vector<double> height;  // bin centre - base_top
  Profile phi, rho, vx, shear_rate;
  double surface_height = not_a_number;  // highest height where phi > surface_fraction * bulk phi
  double bulk_lo = not_a_number, bulk_hi = not_a_number;
  bool bulk_from_options = false;
  int bulk_bins = 0;
  Value phi_bulk, rho_bulk;
  Value v_rms;  // sqrt of the rho-weighted mean of vx^2 over the bins above the base

  // Stress (only with has_stress)
  Profile sigma_xx, sigma_yy, sigma_zz, sigma_xz;  // sigma_xz symmetrised
  std::vector<double> cauchy_sigma_zz;             // g cos(theta) * integral_z^top rho dz'
  fit::LinearFit sigma_zz_fit;                     // sigma_zz = a + b height in the bulk
  Value h;                                         // -a / b
  double expected_slope = not_a_number;            // -rho_bulk g cos(theta)
  Value slope_ratio;                               // b / expected_slope
  double cauchy_max_rel_dev = not_a_number, cauchy_rms_rel_dev = not_a_number;
  Value shear_ratio;                 // sigma_xz / sigma_zz, to compare with tan(theta)
  fit::ProportionalFit bagnold_fit;  // gamma_dot = A sqrt(sigma_xz) in the bulk
  Value A_bagnold;                   // from bagnold_fit
  fit::LinearFit velocity_fit;       // vx = v0 + c [1 - ((h - z)/h)^(3/2)] in the bulk
  Value A_velocity;                  // from c = A h^(3/2) (2/3) sqrt(rho g sin(theta))
  Value chi, syy_over_szz, syy_over_sxx;
  Profile stress_angle_deg;                      // 2 phi per bin, degrees
  double stress_angle_fluid_deg = not_a_number;  // asin(tan(theta)): sigma_xx = sigma_zz
  fit::ExponentialApproachFit stress_angle_fit;  // over 0 <= height <= h, s = h - height
  Value stress_angle_surface_deg, stress_angle_bulk_deg, stress_angle_delta;
  Value kinetic_share_xz, kinetic_share_zz, kinetic_share_xx;

  // Time series
  fit::LinearFit msd_z_fit, msd_y_fit;  // msd = a + b (t - msd_t0) over the later part
  double msd_fit_from = not_a_number;   // first time of the fit
  Value D_z, D_y;                       // b / 2
};

// The stress angle 2 phi (radians) of the Mohr circle through A(szz, sxz) and B(sxx, -sxz);
// NaN when no tangent from the origin exists (the circle contains the origin).
double mohr_stress_angle(double sigma_xx, double sigma_zz, double sigma_xz);

// Bulk interval, unless overridden: the surface is the highest height where phi crosses
// surface_fraction times the bulk phi; the bulk excludes max(3 d, 0.15 h) above the base and below
// the surface (h the effective height from sigma_zz, or the surface height without stress),
// found by iterating bulk phi -> surface -> interval twice.
// Throws AnalysisError when no window is left or the pile has no bulk.
RunAnalysis analyze_run(const RunData& run, const AnalysisOptions& options = {});

// ------------------------------------------------------------------ several runs

struct RunPoint {
  std::string name;
  int dimension = 3;
  double theta_deg = not_a_number, pile_H = not_a_number;
  Value v_rms, phi_bulk;
};

// <v^2>^(1/2) = c H^alpha for runs at one tilt (within 1e-6 degrees), each with two distinct H or more.
struct VelocityScaling {
  double theta_deg = 0;
  std::vector<int> runs;  // indices into the points
  fit::PowerLawFit fit;
};
std::vector<VelocityScaling> velocity_scaling(const std::vector<RunPoint>& points);

// phi_bulk = a + b theta (degrees); theta_r where the line reaches phi_max, and phi at a given theta_r.
struct PackingVsTilt {
  fit::LinearFit line;
  double phi_max = not_a_number;
  Value theta_r;
  double theta_r_given = not_a_number;
  Value phi_at_theta_r_given;
};
// The paper's phi_max (Sec. IV C): 0.590 in 3D, 0.815 in 2D.
double paper_phi_max(int dimension);
// phi_max NaN: paper_phi_max. Throws AnalysisError for fewer than two distinct tilts or mixed dimensions.
PackingVsTilt packing_vs_tilt(const std::vector<RunPoint>& points, double phi_max = not_a_number,
                              double theta_r_given = not_a_number);

}  // namespace bagnold::analysis
