#pragma once
// The neighbor skin checked in the frame of the pile's mean flow.
//
// A list built with skin s holds every pair closer than R_i + R_j + s. A pair left out can touch
// only once its separation has changed by more than s. LAMMPS bounds that change by twice the
// largest displacement: rebuild once some grain has moved s/2. In a chute flow the fastest grains
// (the surface's, 15 d per time unit in LAMMPS's benchmark) cross s/2 every 30-odd steps, though
// their neighbours move with them.
//
// Here each grain's displacement is measured from where a mean flow V(z) would have carried it:
// p_i = |Δx_i − t V(z_i)|, with z_i its height at the build and t the time since. V is a straight
// line fitted at the build, V(z) = V(0) + z V', with L = |V'|. For a pair with |d| ≥ R_i + R_j + s
// at the build, |V(z_i) − V(z_j)| ≤ L |z_i − z_j| ≤ L |d|, so at time t
//   |d(t)| ≥ |d| (1 − L t) − p_i − p_j.
// That stays ≥ R_i + R_j while
//   2 max p + L t (2 R_max + s) ≤ s,
// so the list misses no contact. With V = 0 this is LAMMPS's check, bit for bit.
//
// This needs a ghost's height to be its owner's: true for the periodic images in x and y. A box
// periodic in z gets no shear (V' = 0: a uniform drift, which is still exact).
// A frozen grain never moves: its p is t |V(z_i)|, counted from the build (frozen_speed). The
// frame is taken only where it predicts longer intervals than LAMMPS's check (choose_frame).
// Owned grains also stay within a ghost cut of where they were built (top_speed): the rebuild
// that wraps them into the box and hands them to their rank still comes that often.
#include <array>
#include <cmath>

#include "Pack.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// What the mean flow alone moves a grain from height z over the time since the build:
// base + z per_z. Zero: LAMMPS's check. The drift's skin check subtracts it
// (kernels/VelocityVerlet.hpp).
struct FlowShift {
  Vec3 base{0, 0, 0};
  Vec3 per_z{0, 0, 0};
};

// |Δx − (base + z_built per_z)|², from a displacement since the build in components (doubles, or
// packs of them: the drift's per-grain and packed forms round alike)
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T squared_in_frame(const T moved0, const T moved1, const T moved2, const T z_built,
                                               const FlowShift& s) {
  return squared_distance(moved0 - mul_add(T(s.per_z.x), z_built, T(s.base.x)),
                          moved1 - mul_add(T(s.per_z.y), z_built, T(s.base.y)),
                          moved2 - mul_add(T(s.per_z.z), z_built, T(s.base.z)));
}

// The frame of one neighbor list: V(z) = at_zero + z shear, and what the skin check needs of it.
struct SkinFrame {
  bool in_use = false;  // false: LAMMPS's check
  Vec3 at_zero{0, 0, 0};
  Vec3 shear{0, 0, 0};      // dV/dz
  double shear_rate = 0;    // L = |shear|
  double frozen_speed = 0;  // the largest |V(z)| of a frozen grain
  double top_speed = 0;     // the largest |V(z)| of any owned grain
  FlowShift shift(const double t) const { return in_use ? FlowShift{t * at_zero, t * shear} : FlowShift{}; }
};

// The fit's inputs in fixed point, so that their sums are exact: the same on any thread count
// and any number of ranks, and so the same rebuild steps. A height is z / z_unit, a velocity
// component v / v_unit, each rounded to an integer of at most 2^16; the units come from the
// largest |z| and |v| (exact maxima). Sums: n, Σz, Σz², Σv (3), Σ v z (3), over the owned grains
// (a frozen one with v = 0). With 2^16 each, a sum of products stays below 2^63 up to 2^31 grains.
struct FlowFitSums {
  long n = 0, z = 0, zz = 0, v[3] = {0, 0, 0}, vz[3] = {0, 0, 0};
};
static_assert(sizeof(FlowFitSums) == 9 * sizeof(long), "summed over ranks as 9 longs");
constexpr double kFitScale = 65536.0;

// the largest |z| and |v component| of the owned grains (a frozen grain's v counts as 0)
template <class ExecSpace, class MemorySpace, Precision P>
std::array<double, 2> flow_fit_ranges(const ExecSpace& space, const Particles<MemorySpace, P>& p) {
  const auto x = p.x;
  const auto v = p.v;
  const auto frozen = p.frozen;
  std::array<double, 2> r{0, 0};
  Kokkos::parallel_reduce(
      "SkinFrame::fit_ranges", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& z_max, double& v_max) {
        // (a NaN counts as 1e300, which the caller takes for "no frame": it fits none to it)
        double z = Kokkos::Experimental::fabs(x(i, 2));
        z = z == z ? z : 1e300;
        z_max = z > z_max ? z : z_max;
        if (frozen(i)) return;
        for (int c = 0; c < 3; ++c) {
          double a = Kokkos::Experimental::fabs(v(i, c));
          a = a == a ? a : 1e300;
          v_max = a > v_max ? a : v_max;
        }
      },
      Kokkos::Max<double>(r[0]), Kokkos::Max<double>(r[1]));
  return r;
}

template <class ExecSpace, class MemorySpace, Precision P>
FlowFitSums flow_fit_sums(const ExecSpace& space, const Particles<MemorySpace, P>& p, const double z_unit,
                          const double v_unit) {
  const auto x = p.x;
  const auto v = p.v;
  const auto frozen = p.frozen;
  FlowFitSums s;
  Kokkos::parallel_reduce(
      "SkinFrame::fit_sums", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, long& n, long& z, long& zz, long& v0, long& v1, long& v2, long& vz0, long& vz1,
                    long& vz2) {
        // (rounded to the nearest integer; the caller made sure every value is finite)
        const long zi = static_cast<long>(Kokkos::Experimental::floor(x(i, 2) / z_unit + 0.5));
        long vi[3] = {0, 0, 0};
        if (!frozen(i))
          for (int c = 0; c < 3; ++c) vi[c] = static_cast<long>(Kokkos::Experimental::floor(v(i, c) / v_unit + 0.5));
        n += 1;
        z += zi;
        zz += zi * zi;
        v0 += vi[0];
        v1 += vi[1];
        v2 += vi[2];
        vz0 += vi[0] * zi;
        vz1 += vi[1] * zi;
        vz2 += vi[2] * zi;
      },
      s.n, s.z, s.zz, s.v[0], s.v[1], s.v[2], s.vz[0], s.vz[1], s.vz[2]);
  return s;
}

// The least-squares line V(z) = at_zero + z shear through the sums (shear = 0 when the box is
// periodic in z, or when the grains span no height). Returns in_use = false if there is nothing to fit.
inline SkinFrame fit_mean_flow(const FlowFitSums& s, const double z_unit, const double v_unit, const bool periodic_z) {
  SkinFrame f;
  if (s.n < 2) return f;
  const double n = double(s.n), z = double(s.z), zz = double(s.zz);
  const double det = n * zz - z * z;
  const bool line = !periodic_z && det > 1e-12 * n * zz;
  double at_zero[3], shear[3];
  for (int c = 0; c < 3; ++c) {
    const double v = double(s.v[c]), vz = double(s.vz[c]);
    const double b = line ? (n * vz - z * v) / det : 0.0;  // in units of v_unit / z_unit
    shear[c] = b * v_unit / z_unit;
    at_zero[c] = (v - b * z) / n * v_unit;
  }
  f.in_use = true;
  f.at_zero = {at_zero[0], at_zero[1], at_zero[2]};
  f.shear = {shear[0], shear[1], shear[2]};
  f.shear_rate = std::sqrt(norm2(f.shear));
  return f;
}

// How the grains spread about V at the build, squared: the largest |v - V(z)| of a moving grain,
// the largest |v| of a moving grain, the largest |V(z)| of a frozen one and of any one.
struct FlowSpread {
  double deviation2 = 0, speed2 = 0, frozen2 = 0, reference2 = 0;
};
static_assert(sizeof(FlowSpread) == 4 * sizeof(double), "reduced over ranks as 4 doubles");

template <class ExecSpace, class MemorySpace, Precision P>
FlowSpread flow_spread(const ExecSpace& space, const Particles<MemorySpace, P>& p, const Vec3 at_zero,
                       const Vec3 shear) {
  const auto x = p.x;
  const auto v = p.v;
  const auto frozen = p.frozen;
  FlowSpread r;
  Kokkos::parallel_reduce(
      "SkinFrame::spread", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& deviation2, double& speed2, double& frozen2, double& reference2) {
        const Vec3 flow = at_zero + x(i, 2) * shear;
        const double f2 = norm2(flow);
        reference2 = f2 > reference2 ? f2 : reference2;
        if (frozen(i)) {
          frozen2 = f2 > frozen2 ? f2 : frozen2;
          return;
        }
        const Vec3 vi = load(v, i);
        double d2 = norm2(vi - flow), s2 = norm2(vi);
        if (!(d2 == d2)) d2 = 1e300;  // (a NaN must not make the frame look good)
        if (!(s2 == s2)) s2 = 1e300;
        deviation2 = d2 > deviation2 ? d2 : deviation2;
        speed2 = s2 > speed2 ? s2 : speed2;
      },
      Kokkos::Max<double>(r.deviation2), Kokkos::Max<double>(r.speed2), Kokkos::Max<double>(r.frozen2),
      Kokkos::Max<double>(r.reference2));
  return r;
}

// The frame with its speeds filled in from the (global) spread, kept where the growth rate of
// its measure, 2 p + L (2 R_max + skin), is below that of LAMMPS's check, 2 |v|max, were the
// grains to keep their present velocities; LAMMPS's check (in_use = false) otherwise.
inline SkinFrame choose_frame(SkinFrame f, const FlowSpread& spread, const double ghost_cut) {
  if (!f.in_use) return f;
  const double deviation = std::sqrt(spread.deviation2), speed = std::sqrt(spread.speed2);
  f.frozen_speed = std::sqrt(spread.frozen2);
  f.top_speed = std::sqrt(spread.reference2);
  const double rate_in_frame = 2.0 * std::max(deviation, f.frozen_speed) + f.shear_rate * ghost_cut;
  const bool finite = std::isfinite(rate_in_frame) && std::isfinite(f.top_speed) && std::isfinite(norm2(f.at_zero));
  if (!(finite && rate_in_frame < 2.0 * speed)) return SkinFrame{};
  return f;
}

}  // namespace bagnold
