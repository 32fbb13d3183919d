#pragma once
// The per-bin sums of a profile sample and the shape of the bins: shared by the device kernels
// (kernels/Profiles.hpp) and the host code that turns sums into profiles (no Kokkos here).
namespace bagnold {

namespace field {
enum : int {
  Volume = 0,                   // grain volume inside the bin (every grain, frozen ones included)
  MassShare,                    // grain mass times the fraction of its volume inside the bin
  Number,                       // moving grains by centre
  Mass,                         // their mass
  Momentum,                     // 3 columns: sum m v_a
  SecondMoment = Momentum + 3,  // 9 columns: sum m v_a v_b, [a][b] row-major
  Contacts = SecondMoment + 9,  // contacts of moving grains, by centre
  ContactStress,                // 9 columns: sum r_a F_b of contacts' shares, [a][b] row-major
  Count = ContactStress + 9
};
}  // namespace field

struct ProfileGridShape {
  double z_lo = 0;  // lower edge of bin 0 (bins) or centre of point 0 minus half a spacing (gaussian)
  double bin_width = 0.5;
  int n_bins = 0;
  int dim = 3;
  bool gaussian = false;
  double width = 0.5;  // Gaussian standard deviation
};

}  // namespace bagnold
