#include "io/ProfileWindow.hpp"

#include <cmath>

namespace bagnold {

ProfileWindow finish_window(const std::vector<double>& sums, const ProfileGridShape& grid, double area, long samples,
                            bool has_stress, int dimension) {
  ProfileWindow w;
  w.samples = samples;
  w.has_stress = has_stress;
  const int n = grid.n_bins;
  const double nan = std::nan("");
  const double volume = area * grid.bin_width * static_cast<double>(samples);  // bin volume x samples
  auto at = [&](int b, int f) { return sums[static_cast<size_t>(b) * field::Count + f]; };
  auto resize = [n](std::vector<double>& v, size_t per_bin = 1) { v.assign(static_cast<size_t>(n) * per_bin, 0.0); };
  for (std::vector<double>* v : {&w.z, &w.phi, &w.rho, &w.number, &w.vx, &w.vy, &w.vz, &w.shear_rate, &w.T_x, &w.T_y,
                                 &w.T_z, &w.T, &w.coordination})
    resize(*v);
  resize(w.stress_kinetic, 9);
  if (has_stress) resize(w.stress_contact, 9), resize(w.stress, 9);
  for (int b = 0; b < n; ++b) {
    w.z[b] = grid.z_lo + (b + 0.5) * grid.bin_width;
    w.phi[b] = at(b, field::Volume) / volume;
    w.rho[b] = at(b, field::MassShare) / volume;
    w.number[b] = at(b, field::Number) / samples;
    const double mass = at(b, field::Mass);
    const bool occupied = mass > 0;
    double mean_v[3];
    for (int a = 0; a < 3; ++a) mean_v[a] = occupied ? at(b, field::Momentum + a) / mass : nan;
    w.vx[b] = mean_v[0], w.vy[b] = mean_v[1], w.vz[b] = mean_v[2];
    // sum m (v - <v>)_a (v - <v>)_b = sum m v_a v_b - M <v>_a <v>_b, <v> the window's mean of the bin
    for (int a = 0; a < 3; ++a)
      for (int c = 0; c < 3; ++c) {
        const double moment = occupied ? at(b, field::SecondMoment + 3 * a + c) - mass * mean_v[a] * mean_v[c] : 0.0;
        w.stress_kinetic[9 * b + 3 * a + c] = moment / volume;
        if (has_stress) {
          const double contact = at(b, field::ContactStress + 3 * a + c) / volume;
          w.stress_contact[9 * b + 3 * a + c] = contact;
          w.stress[9 * b + 3 * a + c] = contact + moment / volume;
        }
      }
    auto temperature = [&](int a) { return occupied ? w.stress_kinetic[9 * b + 4 * a] * volume / mass : nan; };
    w.T_x[b] = temperature(0), w.T_y[b] = temperature(1), w.T_z[b] = temperature(2);
    w.T[b] = dimension == 3 ? (w.T_x[b] + w.T_y[b] + w.T_z[b]) / 3.0 : 0.5 * (w.T_x[b] + w.T_z[b]);
    w.coordination[b] = at(b, field::Number) > 0 ? at(b, field::Contacts) / at(b, field::Number) : nan;
  }
  for (int b = 0; b < n; ++b) {
    const int lo = b > 0 && std::isfinite(w.vx[b - 1]) ? b - 1 : b;
    const int hi = b + 1 < n && std::isfinite(w.vx[b + 1]) ? b + 1 : b;
    w.shear_rate[b] = hi > lo && std::isfinite(w.vx[b]) ? (w.vx[hi] - w.vx[lo]) / (w.z[hi] - w.z[lo]) : nan;
  }
  return w;
}

void add_dissipation(ProfileWindow& w, const std::vector<double>& dissipation, const ProfileGridShape& grid,
                     double area, long samples) {
  const int n = grid.n_bins;
  const double volume = area * grid.bin_width * static_cast<double>(samples);
  w.has_dissipation = true;
  std::vector<double>* out[3] = {&w.dissipation_dashpots, &w.dissipation_friction, &w.dissipation_opened};
  for (int k = 0; k < 3; ++k) {
    out[k]->assign(n, 0.0);
    for (int b = 0; b < n; ++b) (*out[k])[b] = dissipation[3 * b + k] / volume;
  }
}

}  // namespace bagnold
