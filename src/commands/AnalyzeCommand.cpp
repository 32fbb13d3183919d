#include "commands/AnalyzeCommand.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "base/AtomicFile.hpp"
#include "analysis/Gnuplot.hpp"
#include "io/Hdf5.hpp"
#include "io/RunFile.hpp"

namespace bagnold {

namespace {

namespace fs = std::filesystem;
using analysis::AnalysisError;
using analysis::RunAnalysis;
using analysis::RunData;
using analysis::Value;
constexpr double nan = analysis::not_a_number;

// ------------------------------------------------------------------ reading run.h5

// Where we are in the file, for messages: "runs/a/run.h5: /profiles/window_0002".
struct Location {
  std::string file, path;
  [[noreturn]] void fail(const std::string& what) const {
    throw AnalysisError(file + ": " + (path.empty() ? "" : path + ": ") + what);
  }
};

double attr(hid_t object, const Location& at, const std::string& name) {
  if (!h5::has_attr(object, name)) at.fail("missing attribute '" + name + "'");
  try {
    return h5::read_attr_double(object, name);
  } catch (const h5::Error& e) {
    at.fail("attribute '" + name + "' is not a number");
  }
}

double attr_or(hid_t object, const std::string& name, double fallback) {
  if (!h5::has_attr(object, name)) return fallback;
  try {
    return h5::read_attr_double(object, name);
  } catch (const h5::Error&) {
    return fallback;
  }
}

h5::Handle group(hid_t parent, const Location& at, const std::string& name) {
  if (!h5::exists(parent, name)) at.fail("missing group '" + name + "'");
  try {
    return h5::open_group(parent, name);
  } catch (const h5::Error&) {
    at.fail("'" + name + "' is not a group");
  }
}

// A dataset of `values` numbers (values < 0: any length).
std::vector<double> dataset(hid_t parent, const Location& at, const std::string& name, long values = -1) {
  if (!h5::exists(parent, name)) at.fail("missing dataset '" + name + "'");
  h5::Doubles d;
  try {
    d = h5::read_doubles(parent, name);
  } catch (const h5::Error&) {
    at.fail("dataset '" + name + "' cannot be read as numbers");
  }
  if (values >= 0 && static_cast<long>(d.data.size()) != values)
    at.fail("dataset '" + name + "' has " + std::to_string(d.data.size()) + " values, expected " +
            std::to_string(values));
  return d.data;
}

std::vector<analysis::Tensor> tensors(hid_t parent, const Location& at, const std::string& name, long bins) {
  const std::vector<double> flat = dataset(parent, at, name, bins * 9);
  std::vector<analysis::Tensor> out(static_cast<std::size_t>(bins));
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::size_t c = 0; c < 9; ++c) out[i][c] = flat[i * 9 + c];
  return out;
}

void read_scene(hid_t file, const Location& root, RunData& run) {
  const h5::Handle scene = group(file, root, "scene");
  const Location at{root.file, "/scene"};
  run.dimension = static_cast<int>(attr(scene, at, "dimension"));
  if (run.dimension != 2 && run.dimension != 3) at.fail("attribute 'dimension' is neither 2 nor 3");
  run.g = attr(scene, at, "g");
  run.grain_diameter = attr(scene, at, "grain_diameter");
  run.base_top = attr(scene, at, "base_top");
  run.pile_H = attr(scene, at, "pile_H");
}

void read_series(hid_t file, const Location& root, RunData& run) {
  const h5::Handle ts = group(file, root, "timeseries");
  const Location at{root.file, "/timeseries"};
  analysis::TimeSeries& s = run.series;
  s.time = dataset(ts, at, "time");
  const long n = static_cast<long>(s.time.size());
  s.ke_trans = dataset(ts, at, "ke_trans", n);
  s.ke_rot = dataset(ts, at, "ke_rot", n);
  s.theta_deg = dataset(ts, at, "theta", n);
  s.msd_z = dataset(ts, at, "msd_z", n);
  s.msd_y = run.dimension == 3 ? dataset(ts, at, "msd_y", n) : std::vector<double>(s.time.size(), nan);
  s.msd_t0 = attr_or(ts, "msd_t0", nan);
  if (h5::exists(ts, "closure")) {  // run.energy_budget
    std::vector<std::vector<double>> c;
    for (const std::string& name : bagnold::TimeSeries::budget_names()) c.push_back(dataset(ts, at, name, n));
    for (long k = 0; k < n; ++k) {
      BudgetSample b;
      b.time = s.time[k];
      b.kinetic = s.ke_trans[k] + s.ke_rot[k];
      const auto fields = b.columns();
      for (size_t f = 0; f < fields.size(); ++f) *fields[f] = c[f][k];
      s.budget.push_back(b);
    }
  }
}

void read_profiles(hid_t file, const Location& root, RunData& run) {
  const h5::Handle profiles = group(file, root, "profiles");
  const Location at{root.file, "/profiles"};
  run.bin_width = attr(profiles, at, "bin_width");
  const long bins = static_cast<long>(attr(profiles, at, "n_bins"));
  run.has_stress = attr(profiles, at, "stress") == 1;
  run.z = dataset(profiles, at, "z", bins);
  for (const std::string& name : h5::children(profiles)) {
    if (name.rfind("window_", 0) != 0) continue;
    const h5::Handle g = group(profiles, at, name);
    const Location w_at{root.file, "/profiles/" + name};
    analysis::ProfileWindow w;
    w.t_start = attr(g, w_at, "t_start");
    w.t_end = attr(g, w_at, "t_end");
    w.theta_deg = attr(g, w_at, "theta");
    w.phi = dataset(g, w_at, "phi", bins);
    w.rho = dataset(g, w_at, "rho", bins);
    w.vx = dataset(g, w_at, "vx", bins);
    w.shear_rate = dataset(g, w_at, "shear_rate", bins);
    if (run.has_stress) {
      w.stress = tensors(g, w_at, "stress", bins);
      w.stress_kinetic = tensors(g, w_at, "stress_kinetic", bins);
    }
    run.windows.push_back(std::move(w));
  }
  if (run.windows.empty()) at.fail("no profile window (window_NNNN) yet");
}

double steady_time_from_summary(const fs::path& summary) {
  std::ifstream in(summary);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("steady_time:", 0) != 0) continue;
    try {
      return std::stod(line.substr(12));
    } catch (const std::exception&) {
      return nan;  // "nan" or "never": no steady state recorded
    }
  }
  return nan;
}

}  // namespace

RunData load_run(const std::string& run_dir) {
  const fs::path path = fs::path(run_dir) / "run.h5";
  const Location root{path.string(), ""};
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) root.fail("no such file");
  RunData run;
  run.name = fs::path(run_dir).lexically_normal().filename().string();
  if (run.name.empty() || run.name == ".")
    run.name = fs::absolute(run_dir).lexically_normal().parent_path().filename().string();
  h5::Handle file;
  try {
    file = h5::open_file(path.string(), false);
  } catch (const h5::Error&) {
    root.fail("not an HDF5 file, or unreadable");
  }
  std::string format;
  try {
    format = h5::has_attr(file, "format") ? h5::read_attr_string(file, "format") : "";
  } catch (const h5::Error&) {
  }
  if (format != "bagnold-run") root.fail("root attribute 'format' is not \"bagnold-run\"");
  const double version = attr(file, root, "format_version");
  if (version != 1) root.fail("format_version " + std::to_string(version) + " (this bagnold reads version 1)");
  read_scene(file, root, run);
  read_series(file, root, run);
  read_profiles(file, root, run);
  run.steady_time = steady_time_from_summary(fs::path(run_dir) / "summary.txt");
  return run;
}

namespace {

// ------------------------------------------------------------------ JSON (nlohmann-json)

using Json = nlohmann::ordered_json;  // members in the order written

Json number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }
Json value(const Value& v) { return Json{{"value", number(v.value)}, {"error", number(v.error)}}; }

Json run_json(const RunAnalysis& a, const std::string& run_dir) {
  Json j;
  j["run"] = a.name;
  j["run_dir"] = run_dir;
  j["dimension"] = a.dimension;
  j["theta_deg"] = number(a.theta_deg);
  j["tan_theta"] = number(a.tan_theta);
  j["pile_H"] = number(a.pile_H);
  j["windows_used"] = a.windows_used;
  j["surface_height"] = number(a.surface_height);
  j["bulk"] = {{"lo", number(a.bulk_lo)},
               {"hi", number(a.bulk_hi)},
               {"from_options", a.bulk_from_options},
               {"bins", number(a.bulk_bins)}};
  j["phi_bulk"] = value(a.phi_bulk);
  j["rho_bulk"] = value(a.rho_bulk);
  j["v_rms"] = value(a.v_rms);
  const bool stress = !a.sigma_zz.mean.empty();
  j["stress_available"] = stress;
  if (stress) {
    j["h"] = value(a.h);
    j["sigma_zz_fit"] = {{"intercept", value({a.sigma_zz_fit.a, a.sigma_zz_fit.sigma_a})},
                         {"slope", value({a.sigma_zz_fit.b, a.sigma_zz_fit.sigma_b})},
                         {"expected_slope", number(a.expected_slope)},
                         {"slope_ratio", value(a.slope_ratio)},
                         {"reduced_chi2", number(a.sigma_zz_fit.reduced_chi2())}};
    j["cauchy"] = {{"max_rel_dev", number(a.cauchy_max_rel_dev)}, {"rms_rel_dev", number(a.cauchy_rms_rel_dev)}};
    j["shear_ratio"] = value(a.shear_ratio);
    j["A_bag_rheology"] = value(a.A_bagnold);
    j["A_bag_velocity"] = value(a.A_velocity);
    j["velocity_fit"] = {{"v0", value({a.velocity_fit.a, a.velocity_fit.sigma_a})},
                         {"c", value({a.velocity_fit.b, a.velocity_fit.sigma_b})}};
    j["chi"] = value(a.chi);
    j["syy_over_szz"] = value(a.syy_over_szz);
    j["syy_over_sxx"] = value(a.syy_over_sxx);
    j["stress_angle"] = {{"surface_deg", value(a.stress_angle_surface_deg)},
                         {"bulk_deg", value(a.stress_angle_bulk_deg)},
                         {"delta", value(a.stress_angle_delta)},
                         {"fluid_limit_deg", number(a.stress_angle_fluid_deg)},
                         {"delta_at_scan_edge", a.stress_angle_fit.delta_at_scan_edge}};
    j["kinetic_share"] = {
        {"xz", value(a.kinetic_share_xz)}, {"zz", value(a.kinetic_share_zz)}, {"xx", value(a.kinetic_share_xx)}};
  }
  j["D_z"] = value(a.D_z);
  j["D_y"] = value(a.D_y);
  j["msd_fit_from"] = number(a.msd_fit_from);
  if (a.has_budget) {
    const PowerBalance& b = a.budget;
    j["energy_budget"] = {{"t_start", number(b.t_start)},
                          {"t_end", number(b.t_end)},
                          {"power_in", number(b.power_in)},
                          {"power_out", number(b.power_out)},
                          {"imbalance", value({b.imbalance, b.error})},
                          {"friction_share", number(b.friction_share)},
                          {"collision_share", number(b.collision_share)},
                          {"opened_share", number(b.opened_share)},
                          {"closure_rate", number(b.closure_rate)}};
  }
  j["notes"] = a.notes;
  j["unavailable"] = a.unavailable;
  return j;
}

// ------------------------------------------------------------------ Markdown

std::string with_error(const Value& v) {
  if (!std::isfinite(v.value)) return "n/a";
  char buf[96];
  if (std::isfinite(v.error))
    std::snprintf(buf, sizeof buf, "%.4g ± %.2g", v.value, v.error);
  else
    std::snprintf(buf, sizeof buf, "%.4g", v.value);
  return buf;
}

std::string plain(double v) { return with_error({v, nan}); }

std::string run_markdown(const RunAnalysis& a) {
  std::string md = "# Analysis of " + a.name + "\n\n";
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "%dD, theta = %.4g deg, H = %.4g, %zu profile windows, bulk %.3g <= z - base_top <= %.3g (%s)\n\n",
                a.dimension, a.theta_deg, a.pile_H, a.windows_used.size(), a.bulk_lo, a.bulk_hi,
                a.bulk_from_options ? "from the options" : "chosen from the profiles");
  md += buf;
  md +=
      "Errors: standard errors of the mean over the profile windows (block averages) or fit errors.\n"
      "Paper: Silbert et al. 2001 (values quoted in its text; figures cited where it gives no number).\n\n"
      "| quantity | this run | paper |\n|---|---|---|\n";
  auto row = [&](const std::string& q, const std::string& v, const std::string& paper) {
    md += "| " + q + " | " + v + " | " + paper + " |\n";
  };
  const double paper_phi_max = analysis::paper_phi_max(a.dimension);
  row("bulk phi", with_error(a.phi_bulk),
      "decreases linearly with theta to " + plain(paper_phi_max) + " at theta_r " +
          (a.dimension == 3 ? "19.4" : "17.8") + " deg (Fig. 12)");
  const bool stress = !a.sigma_zz.mean.empty();
  if (stress) {
    // the weight per area fixes h: rho_bulk h = N m / A, so h = H (grain volume / d^D) / phi_bulk
    const double grain_share = a.dimension == 3 ? M_PI / 6.0 : M_PI / 4.0;
    row("h (sigma_zz = rho g cos(theta) (h - z))", with_error(a.h),
        "H x " + plain(grain_share) + " / phi_bulk = " + plain(a.pile_H * grain_share / a.phi_bulk.value) +
            " (mass balance); H = " + plain(a.pile_H));
    row("sigma_zz slope / (-rho g cos theta)", with_error(a.slope_ratio), "1 (Cauchy, constant density)");
    row("Cauchy: max / rms relative deviation of sigma_zz",
        plain(a.cauchy_max_rel_dev) + " / " + plain(a.cauchy_rms_rel_dev), "0");
    row("sigma_xz / sigma_zz", with_error(a.shear_ratio), "tan theta = " + plain(a.tan_theta));
    row("A_Bag = gamma_dot / sqrt(sigma_xz) (rheology fit)", with_error(a.A_bagnold), "Fig. 18; -> 0 at theta_r in 3D");
    row("A_Bag from the v_x(z) profile", with_error(a.A_velocity), "same as above for Bagnold flow");
    row("chi = (sigma_zz - sigma_xx) / sigma_zz", with_error(a.chi), "small, either sign (Fig. 16)");
    if (a.dimension == 3) {
      row("sigma_yy / sigma_zz", with_error(a.syy_over_szz), "0.80 - 0.85 (15-20% below)");
      row("sigma_yy / sigma_xx", with_error(a.syy_over_sxx), "0.80 - 0.85");
    }
    row("2 phi surface (deg)", with_error(a.stress_angle_surface_deg),
        a.dimension == 3 ? "-> 0 near theta_r (Fig. 14b)" : "Fig. 14a");
    row("2 phi bulk (deg)", with_error(a.stress_angle_bulk_deg),
        "close to asin(tan theta) = " + plain(a.stress_angle_fluid_deg));
    row("2 phi decay length delta (d)", with_error(a.stress_angle_delta), "1.3 - 2.2");
    row("kinetic share xz / zz / xx",
        with_error(a.kinetic_share_xz) + " / " + with_error(a.kinetic_share_zz) + " / " +
            with_error(a.kinetic_share_xx),
        "about 0.01");
  }
  row("D_z (msd_z = 2 D_z t)", with_error(a.D_z), "diffusive (Fig. 5), no value quoted");
  if (a.dimension == 3) row("D_y", with_error(a.D_y), "no value quoted");
  row("<v^2>^(1/2) (rho-weighted vx^2 over the pile)", with_error(a.v_rms), "~ H^1.52");
  if (a.has_budget) {
    const PowerBalance& b = a.budget;
    row("energy budget: power in (gravity) / out (contacts), m g d per time unit",
        plain(b.power_in) + " / " + plain(b.power_out) + ", in - out " + with_error({b.imbalance, b.error}),
        "in = out in a steady flow");
    row("losses: sliding friction / dashpots / opened contacts",
        plain(100 * b.friction_share) + " % / " + plain(100 * b.collision_share) + " % / " +
            plain(100 * b.opened_share) + " %",
        "not given");
  }
  if (!a.unavailable.empty()) {
    md += "\nUnavailable:\n\n";
    for (const std::string& u : a.unavailable) md += "- " + u + "\n";
  }
  if (!a.notes.empty()) {
    md += "\nNotes:\n\n";
    for (const std::string& n : a.notes) md += "- " + n + "\n";
  }
  return md;
}

// ------------------------------------------------------------------ files and plots

void write_atomically(const fs::path& path, const std::string& text) {
  AtomicFile f(path.string());
  if (std::fwrite(text.data(), 1, text.size(), f.handle()) != text.size())
    throw std::runtime_error(path.string() + ": write failed");
  f.commit();
}

std::string cell(double v) {
  if (std::isnan(v)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", v);
  return buf;
}
// gnuplot drops a point whose error bar is NaN: no error is drawn as a zero bar.
std::string error_cell(double e) { return std::isfinite(e) ? cell(e) : "0"; }

std::string profiles_table(const RunAnalysis& a) {
  const bool stress = !a.sigma_zz.mean.empty();
  std::string t = "# height phi phi_err rho rho_err vx vx_err shear_rate shear_rate_err in_bulk";
  if (stress) t += " sxx sxx_err syy syy_err szz szz_err sxz sxz_err cauchy_szz angle_deg angle_err";
  t += "\n# errors: block standard errors over the profile windows (0: not available)\n";
  for (std::size_t i = 0; i < a.height.size(); ++i) {
    const bool bulk = a.height[i] >= a.bulk_lo && a.height[i] <= a.bulk_hi;
    t += cell(a.height[i]);
    for (const analysis::Profile* p : {&a.phi, &a.rho, &a.vx, &a.shear_rate})
      t += " " + cell(p->mean[i]) + " " + error_cell(p->error[i]);
    t += bulk ? " 1" : " 0";
    if (stress) {
      for (const analysis::Profile* p : {&a.sigma_xx, &a.sigma_yy, &a.sigma_zz, &a.sigma_xz})
        t += " " + cell(p->mean[i]) + " " + error_cell(p->error[i]);
      t += " " + cell(a.cauchy_sigma_zz[i]) + " " +
           cell(a.stress_angle_deg.mean.empty() ? NAN : a.stress_angle_deg.mean[i]) + " " +
           error_cell(a.stress_angle_deg.error.empty() ? NAN : a.stress_angle_deg.error[i]);
    }
    t += "\n";
  }
  return t;
}

std::string series_table(const analysis::TimeSeries& s) {
  std::string t = "# time ke_trans ke_rot msd_y msd_z\n";
  for (std::size_t i = 0; i < s.time.size(); ++i)
    t += cell(s.time[i]) + " " + cell(s.ke_trans[i]) + " " + cell(s.ke_rot[i]) + " " + cell(s.msd_y[i]) + " " +
         cell(s.msd_z[i]) + "\n";
  return t;
}

struct Plot {
  std::string name;  // NAME.gp draws NAME.png
  std::string body;  // everything after the terminal lines
};

std::string header(const RunAnalysis& a, const std::string& title, const std::string& x, const std::string& y) {
  char buf[128];
  std::snprintf(buf, sizeof buf, " (%s, theta = %.4g deg)", a.name.c_str(), a.theta_deg);
  return "set title \"" + title + buf + "\"\nset xlabel \"" + x + "\"\nset ylabel \"" + y +
         "\"\nset grid\nset key top right\n";
}

// A depth profile as the paper draws one: height on the vertical axis, from the lowest bin to a
// little above the surface, the bulk's edges as dashed horizontal lines.
std::string profile_header(const RunAnalysis& a, const std::string& title, const std::string& x,
                           const std::string& key) {
  const double lo = a.height.empty() ? 0.0 : std::floor(a.height.front());
  const double top =
      std::isfinite(a.surface_height) ? a.surface_height + 2.0 : (a.height.empty() ? 1.0 : a.height.back());
  std::string t = header(a, title, x, "height above the base, z (d)") + "set key " + key + "\nset yrange [" + cell(lo) +
                  ":" + cell(top) + "]\n";
  for (double z : {a.bulk_lo, a.bulk_hi})
    t += "set arrow from graph 0, first " + cell(z) + " to graph 1, first " + cell(z) +
         " nohead dt 2 lc rgb \"gray50\"\n";
  return t;
}

// f(z), a fit's curve, drawn against height for 0 <= z <= h (a plot element after the first)
std::string curve_of_height(const std::string& f_of_z, double h, const std::string& title) {
  return "[z=0:" + cell(h) + "] '+' using (" + f_of_z + "):(z) with lines title \"" + title + "\"";
}

std::vector<Plot> run_plots(const RunAnalysis& a, const analysis::TimeSeries& s) {
  std::vector<Plot> plots;
  const std::string stress_unit = a.dimension == 3 ? "m g / d^2" : "m g / d";
  plots.push_back({"phi", profile_header(a, "packing fraction", "packing fraction phi", "bottom left") +
                              "plot 'profiles.dat' using 2:1:3 with xerrorbars pt 7 ps 0.6 title \"phi\", " +
                              curve_of_height(cell(a.phi_bulk.value) + " + 0*z", a.bulk_hi, "bulk phi") + "\n"});
  std::string vx = profile_header(a, "flow velocity", "v_x (sqrt(g d))", "top left") +
                   "plot 'profiles.dat' using 6:1:7 with xerrorbars pt 7 ps 0.6 title \"v_x\"";
  if (std::isfinite(a.A_velocity.value))
    vx += ", " + curve_of_height(cell(a.velocity_fit.a) + " + " + cell(a.velocity_fit.b) + " * (1 - ((" +
                                     cell(a.h.value) + " - z) / " + cell(a.h.value) + ")**1.5)",
                                 a.h.value, "Bagnold profile fit");
  plots.push_back({"vx", vx + "\n"});
  plots.push_back(
      {"shear_rate", profile_header(a, "shear rate", "shear rate d v_x / dz (sqrt(g/d))", "top right") +
                         "plot 'profiles.dat' using 8:1:9 with xerrorbars pt 7 ps 0.6 title \"shear rate\"\n"});
  if (!a.sigma_zz.mean.empty()) {
    std::string st = profile_header(a, "stress", "stress (" + stress_unit + ")", "top right") +
                     "plot 'profiles.dat' using 15:1:16 with xerrorbars pt 7 ps 0.5 title \"sigma_zz\", "
                     "'' using 11:1:12 with xerrorbars pt 5 ps 0.5 title \"sigma_xx\", ";
    if (a.dimension == 3) st += "'' using 13:1:14 with xerrorbars pt 9 ps 0.5 title \"sigma_yy\", ";
    st +=
        "'' using 17:1:18 with xerrorbars pt 11 ps 0.5 title \"sigma_xz (sym.)\", "
        "'' using 19:1 with lines lw 2 title \"Cauchy: g cos(theta) int rho\"";
    if (std::isfinite(a.h.value))
      st += ", " + curve_of_height(cell(a.sigma_zz_fit.a) + " + " + cell(a.sigma_zz_fit.b) + " * z", a.h.value,
                                   "bulk fit, h = " + with_error(a.h));
    plots.push_back({"stress", st + "\n"});
    if (std::isfinite(a.A_bagnold.value)) {
      const double inv_a2 = 1.0 / (a.A_bagnold.value * a.A_bagnold.value);
      plots.push_back(
          {"bagnold", header(a, "Bagnold rheology", "shear rate^2 (g/d)", "sigma_xz (" + stress_unit + ")") +
                          "plot 'profiles.dat' using ($8**2):17 with points pt 6 ps 0.6 title \"all bins\", "
                          "'' using ($10 > 0 ? $8**2 : NaN):17 with points pt 7 ps 0.8 title \"bulk\", " +
                          cell(inv_a2) + " * x with lines title \"sigma_xz = gamma_dot^2 / A^2, A = " +
                          with_error(a.A_bagnold) + "\"\n"});
    }
    std::string angle =
        profile_header(a, "Mohr stress angle", "2 phi (deg)", "bottom right") +
        "plot 'profiles.dat' using 20:1:21 with xerrorbars pt 7 ps 0.6 title \"2 phi\", " +
        curve_of_height(cell(a.stress_angle_fluid_deg) + " + 0*z",
                        std::isfinite(a.surface_height) ? a.surface_height : a.bulk_hi, "asin(tan theta)");
    if (std::isfinite(a.stress_angle_delta.value)) {
      const auto& f = a.stress_angle_fit;
      angle += ", " + curve_of_height(cell(f.y_inf) + " + (" + cell(f.y0) + " - " + cell(f.y_inf) + ") * exp(-(" +
                                          cell(a.h.value) + " - z) / " + cell(f.delta) + ")",
                                      a.h.value, "fit, delta = " + with_error(a.stress_angle_delta));
    }
    plots.push_back({"stress_angle", angle + "\n"});
  }
  plots.push_back({"ke", header(a, "kinetic energy", "t (sqrt(d/g))", "energy (m g d)") +
                             "plot 'timeseries.dat' using 1:2 with lines title \"translational\", '' using 1:3 with "
                             "lines title \"rotational\"\n"});
  std::string msd = header(a, "mean-square displacement", "t (sqrt(d/g))", "msd (d^2)") +
                    "set key top left\nplot 'timeseries.dat' using 1:5 with lines title \"msd_z\"";
  if (a.dimension == 3) msd += ", '' using 1:4 with lines title \"msd_y\"";
  const double t0 = s.msd_t0;
  if (std::isfinite(a.D_z.value))
    msd += ", (x >= " + cell(a.msd_fit_from) + " ? " + cell(a.msd_z_fit.a) + " + " + cell(a.msd_z_fit.b) + " * (x - " +
           cell(t0) + ") : NaN) with lines lw 2 title \"fit, D_z = " + with_error(a.D_z) + "\"";
  if (std::isfinite(a.D_y.value))
    msd += ", (x >= " + cell(a.msd_fit_from) + " ? " + cell(a.msd_y_fit.a) + " + " + cell(a.msd_y_fit.b) + " * (x - " +
           cell(t0) + ") : NaN) with lines lw 2 title \"fit, D_y = " + with_error(a.D_y) + "\"";
  plots.push_back({"msd", msd + "\n"});
  return plots;
}

// Writes every .gp, then draws each PNG. Returns the PNGs drawn.
int draw(const fs::path& dir, const std::vector<Plot>& plots, bool render) {
  for (const Plot& p : plots) write_atomically(dir / (p.name + ".gp"), gnuplot::png_terminal(p.name + ".png") + p.body);
  if (!render) return 0;
  const std::string program = gnuplot::find_program();
  int drawn = 0;
  for (const Plot& p : plots) drawn += gnuplot::render(program, dir.string(), p.name + ".gp", p.name + ".png");
  return drawn;
}

void write_run_outputs(const RunAnalysis& a, const RunData& run, const std::string& run_dir, bool plots) {
  const fs::path dir = fs::path(run_dir) / "analysis";
  fs::create_directories(dir);
  write_atomically(dir / "profiles.dat", profiles_table(a));
  write_atomically(dir / "timeseries.dat", series_table(run.series));
  const std::vector<Plot> list = run_plots(a, run.series);
  const int drawn = draw(dir, list, plots);
  write_atomically(dir / "summary.json", run_json(a, run_dir).dump(2) + "\n");
  write_atomically(dir / "summary.md", run_markdown(a));
  std::printf("%s: %s/summary.{json,md}, %d of %zu plots\n", a.name.c_str(), dir.string().c_str(), drawn, list.size());
}

// ------------------------------------------------------------------ several runs

struct MultiResult {
  std::vector<analysis::RunPoint> points;
  std::vector<analysis::VelocityScaling> scaling;
  bool have_packing = false;
  analysis::PackingVsTilt packing;
  std::string packing_unavailable;
};

MultiResult analyze_multi(const std::vector<RunAnalysis>& runs, const AnalyzeOptions& options) {
  MultiResult m;
  for (const RunAnalysis& a : runs)
    m.points.push_back({a.name, a.dimension, a.theta_deg, a.pile_H, a.v_rms, a.phi_bulk});
  m.scaling = analysis::velocity_scaling(m.points);
  try {
    m.packing = analysis::packing_vs_tilt(m.points, options.phi_max, options.theta_r);
    m.have_packing = true;
  } catch (const std::exception& e) {
    m.packing_unavailable = e.what();
  }
  return m;
}

std::string multi_json(const MultiResult& m, const std::vector<Json>& run_jsons) {
  Json j;
  j["runs"] = run_jsons;
  Json groups = Json::array();
  for (const auto& g : m.scaling) {
    std::vector<std::string> names;
    for (int r : g.runs) names.push_back(m.points[static_cast<std::size_t>(r)].name);
    groups.push_back({{"theta_deg", number(g.theta_deg)},
                      {"alpha", value({g.fit.alpha, g.fit.sigma_alpha})},
                      {"prefactor", number(g.fit.c)},
                      {"runs", names}});
  }
  j["velocity_scaling"] = groups;
  if (m.have_packing) {
    const auto& p = m.packing;
    j["packing_vs_tilt"] = {{"intercept", value({p.line.a, p.line.sigma_a})},
                            {"slope_per_deg", value({p.line.b, p.line.sigma_b})},
                            {"phi_max", number(p.phi_max)},
                            {"theta_r_deg", value(p.theta_r)},
                            {"theta_r_given_deg", number(p.theta_r_given)},
                            {"phi_at_theta_r_given", value(p.phi_at_theta_r_given)}};
  } else {
    j["packing_vs_tilt"] = nullptr;
    j["packing_vs_tilt_unavailable"] = m.packing_unavailable;
  }
  j["paper_alpha"] = "1.52 +- 0.05";
  return j.dump(2) + "\n";
}

std::string multi_markdown(const MultiResult& m) {
  std::string md = "# Analysis of " + std::to_string(m.points.size()) +
                   " runs\n\n"
                   "| run | theta (deg) | H | bulk phi | <v^2>^(1/2) |\n|---|---|---|---|---|\n";
  for (const auto& p : m.points)
    md += "| " + p.name + " | " + plain(p.theta_deg) + " | " + plain(p.pile_H) + " | " + with_error(p.phi_bulk) +
          " | " + with_error(p.v_rms) + " |\n";
  md += "\n| quantity | these runs | paper |\n|---|---|---|\n";
  for (const auto& g : m.scaling)
    md += "| alpha, <v^2>^(1/2) ~ H^alpha at theta = " + plain(g.theta_deg) + " deg (" + std::to_string(g.runs.size()) +
          " runs) | " + with_error({g.fit.alpha, g.fit.sigma_alpha}) + " | 1.52 ± 0.05 |\n";
  if (m.scaling.empty()) md += "| alpha | n/a: no tilt with two pile heights or more | 1.52 ± 0.05 |\n";
  if (m.have_packing) {
    const auto& p = m.packing;
    md += "| d phi / d theta (per deg) | " + with_error({p.line.b, p.line.sigma_b}) +
          " | linear near theta_r (Fig. 12) |\n";
    md += "| theta_r where phi = " + plain(p.phi_max) + " | " + with_error(p.theta_r) + " | 19.4 (3D), 17.8 (2D) |\n";
    if (std::isfinite(p.theta_r_given))
      md += "| phi at theta_r = " + plain(p.theta_r_given) + " | " + with_error(p.phi_at_theta_r_given) +
            " | 0.590(5) (3D), 0.815(5) (2D) |\n";
  } else {
    md += "| phi(theta) | n/a: " + m.packing_unavailable + " | |\n";
  }
  return md;
}

std::vector<Plot> multi_plots(const MultiResult& m) {
  std::vector<Plot> plots;
  std::string alpha =
      "set title \"velocity scaling\"\nset xlabel \"H (d)\"\nset ylabel \"<v^2>^(1/2)\"\n"
      "set logscale xy\nset grid\nset key top left\nplot ";
  int index = 0;
  for (const auto& g : m.scaling) {
    alpha += std::string(index ? ", " : "") + "'runs.dat' using (abs($2 - " + cell(g.theta_deg) +
             ") < 1e-6 ? $3 : NaN):4:5 with yerrorbars pt 7 title \"theta = " + plain(g.theta_deg) + "\", " +
             cell(g.fit.c) + " * x**" + cell(g.fit.alpha) +
             " with lines title \"alpha = " + with_error({g.fit.alpha, g.fit.sigma_alpha}) + "\"";
    ++index;
  }
  if (index) plots.push_back({"alpha", alpha + "\n"});
  if (m.have_packing) {
    const auto& p = m.packing;
    // An explicit range reaching theta_r: gnuplot samples functions over the data's range only.
    double lo = p.theta_r.value, hi = p.theta_r.value;
    for (const auto& point : m.points)
      if (std::isfinite(point.theta_deg)) lo = std::fmin(lo, point.theta_deg), hi = std::fmax(hi, point.theta_deg);
    const std::string range = "set xrange [" + cell(lo - 1) + ":" + cell(hi + 1) + "]\n";
    plots.push_back({"phi_theta",
                     "set title \"bulk packing fraction against tilt\"\nset xlabel \"theta (deg)\"\n"
                     "set ylabel \"bulk phi\"\nset grid\nset key top right\n" +
                         range + "plot 'runs.dat' using 2:6:7 with yerrorbars pt 7 title \"runs\", " + cell(p.line.a) +
                         " + " + cell(p.line.b) + " * x with lines title \"linear fit\", " + cell(p.phi_max) +
                         " with lines dt 2 title \"phi_max\"\n"});
  }
  return plots;
}

std::string runs_table(const MultiResult& m) {
  std::string t = "# name theta_deg H v_rms v_rms_err phi_bulk phi_bulk_err\n";
  for (const auto& p : m.points)
    t += p.name + " " + cell(p.theta_deg) + " " + cell(p.pile_H) + " " + cell(p.v_rms.value) + " " +
         error_cell(p.v_rms.error) + " " + cell(p.phi_bulk.value) + " " + error_cell(p.phi_bulk.error) + "\n";
  return t;
}

void write_multi_outputs(const MultiResult& m, const std::vector<Json>& run_jsons, const fs::path& dir, bool plots) {
  fs::create_directories(dir);
  write_atomically(dir / "runs.dat", runs_table(m));
  const std::vector<Plot> list = multi_plots(m);
  const int drawn = draw(dir, list, plots);
  write_atomically(dir / "summary.json", multi_json(m, run_jsons));
  write_atomically(dir / "summary.md", multi_markdown(m));
  std::printf("combined: %s/summary.{json,md}, %d of %zu plots\n", dir.string().c_str(), drawn, list.size());
}

}  // namespace

int analyze_command(const AnalyzeOptions& options) {
  if (options.run_dirs.empty()) {
    std::fprintf(stderr, "bagnold analyze: error: no RUN_DIR given\n");
    return 2;
  }
  analysis::AnalysisOptions analysis_options;
  analysis_options.bulk_lo = options.bulk_lo;
  analysis_options.bulk_hi = options.bulk_hi;
  analysis_options.t_min = options.t_min;

  // Everything is read and analysed before anything is written.
  std::vector<RunData> runs;
  std::vector<RunAnalysis> results;
  try {
    for (const std::string& dir : options.run_dirs) {
      runs.push_back(load_run(dir));
      try {
        results.push_back(analysis::analyze_run(runs.back(), analysis_options));
      } catch (const AnalysisError& e) {
        throw AnalysisError((fs::path(dir) / "run.h5").string() + ": cannot be analysed: " + e.what());
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold analyze: error: %s\n", e.what());
    return 2;
  }

  try {
    std::vector<Json> run_jsons;
    for (std::size_t k = 0; k < runs.size(); ++k) {
      write_run_outputs(results[k], runs[k], options.run_dirs[k], options.plots);
      run_jsons.push_back(run_json(results[k], options.run_dirs[k]));
    }
    if (runs.size() > 1) {
      const fs::path out = options.out_dir.empty() ? fs::path("analysis-multi") : fs::path(options.out_dir);
      write_multi_outputs(analyze_multi(results, options), run_jsons, out, options.plots);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold analyze: error: %s\n", e.what());
    return 1;
  }
  return 0;
}

}  // namespace bagnold
