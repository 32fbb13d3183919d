#pragma once
// One averaging window of depth profiles, computed on the host from the device's per-bin sums
// (kernels/Profiles.hpp) when the window ends. Definitions: docs/output-format.md.
#include <string>
#include <utility>
#include <vector>

#include "kernels/ProfileFields.hpp"

namespace bagnold {

struct ProfileWindow {
  double t_start = 0, t_end = 0, theta = 0;
  long samples = 0;
  bool has_stress = false;
  std::vector<double> z;  // bin centres
  std::vector<double> phi, rho, number, vx, vy, vz, shear_rate, T_x, T_y, T_z, T, coordination;
  std::vector<double> stress_contact, stress_kinetic, stress;  // n_bins x 3 x 3, [bin][a][b]
  // run.energy_budget: the dissipation rate per volume (m g d per time unit per d^3, or d^2 in 2D)
  // by grain centre: the dashpots, sliding friction, opened contacts (kept apart from fields())
  bool has_dissipation = false;
  std::vector<double> dissipation_dashpots, dissipation_friction, dissipation_opened;
  size_t n_bins() const { return z.size(); }
  // Every per-bin field, in the order checkpoints store them.
  std::vector<const std::vector<double>*> fields() const {
    return {&z,
            &phi,
            &rho,
            &number,
            &vx,
            &vy,
            &vz,
            &shear_rate,
            &T_x,
            &T_y,
            &T_z,
            &T,
            &coordination,
            &stress_contact,
            &stress_kinetic,
            &stress};
  }
  std::vector<std::vector<double>*> fields() {
    std::vector<std::vector<double>*> mutable_fields;
    for (const std::vector<double>* f : std::as_const(*this).fields())
      mutable_fields.push_back(const_cast<std::vector<double>*>(f));
    return mutable_fields;
  }
};

// sums: n_bins x field::Count, row-major, summed over `samples` samples; bin volume = area * bin_width.
ProfileWindow finish_window(const std::vector<double>& sums, const ProfileGridShape& grid, double area, long samples,
                            bool has_stress, int dimension);
// dissipation: n_bins x 3 (kernels/ContactSink.hpp's sample_dissipation), over the same samples.
void add_dissipation(ProfileWindow& w, const std::vector<double>& dissipation, const ProfileGridShape& grid,
                     double area, long samples);

}  // namespace bagnold
