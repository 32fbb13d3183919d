#pragma once
// Depth profiles sampled on the device: per-bin sums accumulated over the samples of one window
// (field layout below), turned into averages on the host when the window ends (src/ProfileSampler).
// Two ways to spread a grain or a contact over the bins, chosen per sampler:
//   bins     - exact geometry: the volume (area in 2D) of each grain inside each bin, each contact
//              branch vector split by its length inside each bin, velocities by centre;
//   gaussian - coarse-grained with a Gaussian kernel of standard deviation w in z, evaluated at
//              the bin centres (the branch vector's line integral of the kernel is an erf difference).
#include <Kokkos_Core.hpp>
#include <Kokkos_ScatterView.hpp>
#include <cmath>

#include "NeighborList.hpp"
#include "ProfileFields.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// The device side of the grid: where a grain or a branch vector falls.
struct ProfileGrid : ProfileGridShape {
  ProfileGrid() = default;
  explicit ProfileGrid(const ProfileGridShape& shape) : ProfileGridShape(shape) {}
  KOKKOS_INLINE_FUNCTION double centre(int b) const { return z_lo + (b + 0.5) * bin_width; }
  KOKKOS_INLINE_FUNCTION int bin_of(double z) const {
    return static_cast<int>(Kokkos::Experimental::floor((z - z_lo) / bin_width));
  }
  KOKKOS_INLINE_FUNCTION int clamp(int b) const { return b < 0 ? 0 : (b >= n_bins ? n_bins - 1 : b); }
  // Range of bins within `reach` of [lo, hi] (inclusive, clamped): where a kernel is non-negligible.
  KOKKOS_INLINE_FUNCTION void span(double lo, double hi, int& first, int& last) const {
    const double reach = gaussian ? 5.0 * width : 0.0;
    first = clamp(bin_of(lo - reach));
    last = clamp(bin_of(hi + reach));
  }
  // Gaussian kernel weight of a point at z for evaluation point b, times the bin width so that the
  // bins' and the kernel's sums share the same normalisation (divide by area * bin_width).
  KOKKOS_INLINE_FUNCTION double point_weight(int b, double z) const {
    const double s = (centre(b) - z) / width;
    return bin_width * Kokkos::Experimental::exp(-0.5 * s * s) / (width * 2.5066282746310002);
  }
  // Share of the segment z in [a, c] (a != c allowed in either order) attributed to point b.
  KOKKOS_INLINE_FUNCTION double segment_weight(int b, double a, double c) const {
    const double lo = a < c ? a : c, hi = a < c ? c : a;
    if (!gaussian) {
      const double b_lo = z_lo + b * bin_width, b_hi = b_lo + bin_width;
      if (hi - lo < 1e-12 * bin_width) return (lo >= b_lo && lo < b_hi) ? 1.0 : 0.0;
      const double in = (hi < b_hi ? hi : b_hi) - (lo > b_lo ? lo : b_lo);
      return in > 0 ? in / (hi - lo) : 0.0;
    }
    if (hi - lo < 1e-6 * width) return point_weight(b, 0.5 * (lo + hi));
    const double k = 0.7071067811865476 / width;  // 1 / (sqrt(2) w)
    return bin_width * 0.5 * (erf(k * (centre(b) - lo)) - erf(k * (centre(b) - hi))) / (hi - lo);
  }
  // Volume (3D) or area (2D) of a grain of radius r centred at zc between heights lo and hi.
  KOKKOS_INLINE_FUNCTION double slab_volume(double r, double zc, double lo, double hi) const {
    const double s1 = (lo - zc) < -r ? -r : ((lo - zc) > r ? r : lo - zc);
    const double s2 = (hi - zc) < -r ? -r : ((hi - zc) > r ? r : hi - zc);
    if (s2 <= s1) return 0.0;
    if (dim == 3) return 3.141592653589793 * (r * r * (s2 - s1) - (s2 * s2 * s2 - s1 * s1 * s1) / 3.0);
    return chord_integral(r, s2) - chord_integral(r, s1);
  }
  // integral of the chord length 2 sqrt(r^2 - s^2) from 0 to s: a disc's area below height s
  KOKKOS_INLINE_FUNCTION static double chord_integral(double r, double s) {
    const double q = r * r - s * s;
    return s * Kokkos::Experimental::sqrt(q > 0 ? q : 0.0) + r * r * Kokkos::Experimental::asin(s / r);
  }
  KOKKOS_INLINE_FUNCTION double grain_volume(double r) const {
    return dim == 3 ? 4.0 / 3.0 * 3.141592653589793 * r * r * r : 3.141592653589793 * r * r;
  }
  // Share of a grain's volume attributed to bin b.
  KOKKOS_INLINE_FUNCTION double volume_weight(int b, double r, double zc) const {
    if (gaussian) return grain_volume(r) * point_weight(b, zc);
    const double b_lo = z_lo + b * bin_width;
    return slab_volume(r, zc, b_lo, b_lo + bin_width);
  }
  // Weight of a grain's centre for bin b (1 for its own bin).
  KOKKOS_INLINE_FUNCTION double centre_weight(int b, double zc) const {
    if (gaussian) return point_weight(b, zc);
    return bin_of(zc) == b ? 1.0 : 0.0;
  }
};

template <class MemorySpace>
using ProfileSums = Kokkos::View<double**, Kokkos::LayoutRight, MemorySpace>;  // (n_bins, field::Count)

// Grain fields of one sample: volume and mass shares of every grain, velocity moments and
// contact counts of moving ones. Contacts are counted geometrically from the neighbor list
// (plus a flat wall under the pile when there is one).
template <class ExecSpace, class MemorySpace, Precision P>
void sample_grain_fields(const ExecSpace& space, const Particles<MemorySpace, P>& p,
                         const NeighborList<MemorySpace, P>& list, const ProfileGrid& grid, bool flat_wall,
                         double wall_z, const ProfileSums<MemorySpace>& sums) {
  const auto x = p.x;
  const auto v = p.v;
  const auto radius = p.radius;
  const auto mass = p.mass;
  const auto frozen = p.frozen;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  const int n_rows = list.n_rows;
  const int n_owned = p.n_owned;
  const bool half = list.half;
  const ProfileGrid g = grid;
  // contacts of each owned grain: its own row, and in a half list the rows that hold it as partner
  Kokkos::View<int*, MemorySpace> contacts_of("Profiles::contacts_of", n_owned);
  Kokkos::parallel_for(
      "Profiles::count_contacts", Kokkos::RangePolicy<ExecSpace>(space, 0, n_rows), KOKKOS_LAMBDA(const int i) {
        if (frozen(i)) return;
        int n = 0;
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = partners(s);
          const double radsum = radius(i) + radius(j);
          if (norm2(load(x, i) - load(x, j)) >= radsum * radsum) continue;
          ++n;
          if (half && j < n_owned && !frozen(j)) Kokkos::atomic_increment(&contacts_of(j));
        }
        Kokkos::atomic_add(&contacts_of(i), n);
      });
  // Every grain adds to the few bins around it, so threads contend for the same sums: a scatter
  // view gives each host thread its own copy (atomics only on a GPU) and adds them up afterwards.
  using Scatter = Kokkos::Experimental::ScatterView<double**, Kokkos::LayoutRight, ExecSpace>;
  Scatter scatter(sums);
  Kokkos::parallel_for(
      "Profiles::sample_grains", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), KOKKOS_LAMBDA(const int i) {
        auto out = scatter.access();
        const double zc = x(i, 2);
        const double r = radius(i);
        const double m = mass(i);
        const double share = m / g.grain_volume(r);
        int first, last;
        g.span(zc - r, zc + r, first, last);
        for (int b = first; b <= last; ++b) {
          const double vol = g.volume_weight(b, r, zc);
          if (vol == 0.0) continue;
          out(b, field::Volume) += vol;
          out(b, field::MassShare) += share * vol;
        }
        if (frozen(i)) return;
        int contacts = contacts_of(i);
        if (flat_wall && zc - wall_z < r) ++contacts;
        const double vel[3] = {v(i, 0), v(i, 1), v(i, 2)};
        g.span(zc, zc, first, last);
        for (int b = first; b <= last; ++b) {
          const double w = g.centre_weight(b, zc);
          if (w == 0.0) continue;
          out(b, field::Number) += w;
          out(b, field::Mass) += w * m;
          out(b, field::Contacts) += w * contacts;
          for (int a = 0; a < 3; ++a) {
            out(b, field::Momentum + a) += w * m * vel[a];
            for (int c = 0; c < 3; ++c) out(b, field::SecondMoment + 3 * a + c) += w * m * vel[a] * vel[c];
          }
        }
      });
  ProfileSums<MemorySpace> target = sums;  // (a handle on the same sums: contribute takes it by reference)
  Kokkos::Experimental::contribute(space, target, scatter);
}

// The mean-square displacement's reference: when it was set, the bulk slab, and how many grains
// (of all ranks) count. Each grain's own reference travels with it (Particles::msd_reference).
struct MsdReference {
  double t0 = std::nan("");
  double z_lo = 0, z_hi = 0;
  long grains = 0;
};

// Sets every owned grain's reference; returns this rank's count of bulk grains.
template <class ExecSpace, class MemorySpace, Precision P>
long set_msd_reference(const ExecSpace& space, Particles<MemorySpace, P>& p, double length_y, double z_lo,
                       double z_hi) {
  p.tracks_msd = true;
  p.reserve_owned_only(p.n_owned);
  const auto x = p.x;
  const auto image = p.image;
  const auto frozen = p.frozen;
  const auto ref = p.msd_reference;
  long grains = 0;
  Kokkos::parallel_reduce(
      "Profiles::msd_reference", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, long& n) {
        const bool in = !frozen(i) && x(i, 2) >= z_lo && x(i, 2) < z_hi;
        ref(i, 0) = x(i, 1) + image(i, 1) * length_y;
        ref(i, 1) = x(i, 2);
        ref(i, 2) = in ? 1.0 : 0.0;
        n += in;
      },
      grains);
  return grains;
}

// Mean-square displacement about the bulk grains' mean displacement (a drift of the whole pile,
// in y from momentum the base has not yet taken out, or a dilation in z, is not diffusion).
struct MeanSquareDisplacement {
  double y = 0, z = 0;
};

// Sums over one rank's bulk grains of dy, dz, dy^2, dz^2; they add up over ranks.
struct MsdSums {
  double y = 0, z = 0, yy = 0, zz = 0;
  MeanSquareDisplacement of(long grains) const {
    const double n = static_cast<double>(grains);
    return {yy / n - (y / n) * (y / n), zz / n - (z / n) * (z / n)};
  }
};

template <class ExecSpace, class MemorySpace, Precision P>
MsdSums msd_sums(const ExecSpace& space, const Particles<MemorySpace, P>& p, double length_y) {
  if (!p.tracks_msd) return {};
  const auto x = p.x;
  const auto image = p.image;
  const auto ref = p.msd_reference;
  double sy = 0, sz = 0, syy = 0, szz = 0;
  Kokkos::parallel_reduce(
      "Profiles::msd", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& ay, double& az, double& ayy, double& azz) {
        if (ref(i, 2) == 0.0) return;
        const double dy = x(i, 1) + image(i, 1) * length_y - ref(i, 0);
        const double dz = x(i, 2) - ref(i, 1);
        ay += dy;
        az += dz;
        ayy += dy * dy;
        azz += dz * dz;
      },
      sy, sz, syy, szz);
  return {sy, sz, syy, szz};
}

}  // namespace bagnold
