#pragma once
// The neighbor skin checked in the frame of the pile's mean flow.
//
// A list built with skin s holds every pair closer than R_i + R_j + s. A pair left out can touch
// only once its separation has changed by more than s. LAMMPS bounds that change by twice the
// largest displacement: rebuild once some grain has moved s/2. In a chute flow the fastest grains
// (the surface's, 15 d/τ in LAMMPS's benchmark) cross s/2 every 30-odd steps, though their
// neighbours move with them.
//
// Here each grain's displacement is measured from where a mean flow V(z) would have carried it:
// p_i = |Δx_i − τ V(z_i)|, with z_i its height and τ the time since the build. V is a straight
// line fitted at the build, V(z) = V(0) + z V', with L = |V'|. For a pair with |d| ≥ R_i + R_j + s
// at the build, |V(z_i) − V(z_j)| ≤ L |d|, so after a time τ
//   |d(τ)| ≥ |d| (1 − L τ) − p_i − p_j.
// That stays ≥ R_i + R_j while
//   2 max p + L τ (2 R_max + s) ≤ s,
// so the list misses no contact. With V = 0 this is LAMMPS's check, bit for bit.
//
// A frozen grain never moves: its p is τ |V(z_i)|, counted from the build (frozen_speed). The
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

// One component of a displacement since the build less the mean flow's part, base + z_built per_z
// (a double or a pack of them: the drift's two forms round alike)
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T less_flow(const T moved, const T z_built, const T base, const T per_z) {
  return moved - mul_add(per_z, z_built, base);
}

// The frame of one neighbor list: V(z) = at_zero + z shear, and what the skin check needs of it.
struct SkinFrame {
  Vec3 at_zero{0, 0, 0};
  Vec3 shear{0, 0, 0};      // dV/dz
  double shear_rate = 0;    // L = |shear|
  double frozen_speed = 0;  // the largest |V(z)| of a frozen grain
  double top_speed = 0;     // the largest |V(z)| of any owned grain
  bool still() const { return shear_rate == 0 && top_speed == 0; }
  FlowShift shift(const double tau) const { return {tau * at_zero, tau * shear}; }
};

// Sums over the owned grains (a frozen one counts with v = 0) for the least-squares line of
// velocity against height: n, Σz, Σz², Σv (3), Σ v z (3).
template <class ExecSpace, class MemorySpace>
std::array<double, 9> flow_fit_sums(const ExecSpace& space, const Particles<MemorySpace>& p) {
  const auto x = p.x;
  const auto v = p.v;
  const auto frozen = p.frozen;
  std::array<double, 9> s{};
  Kokkos::parallel_reduce(
      "SkinFrame::fit_sums", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& n, double& z, double& zz, double& v0, double& v1, double& v2, double& vz0,
                    double& vz1, double& vz2) {
        const double zi = x(i, 2);
        const Vec3 vi = frozen(i) ? Vec3{0, 0, 0} : load(v, i);
        n += 1;
        z += zi;
        zz += zi * zi;
        v0 += vi.x;
        v1 += vi.y;
        v2 += vi.z;
        vz0 += vi.x * zi;
        vz1 += vi.y * zi;
        vz2 += vi.z * zi;
      },
      s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8]);
  return s;
}

// How the grains spread about V at the build, squared: the largest |v - V(z)| of a moving grain,
// the largest |v| of a moving grain, the largest |V(z)| of a frozen one and of any one.
struct FlowSpread {
  double deviation2 = 0, speed2 = 0, frozen2 = 0, reference2 = 0;
};

template <class ExecSpace, class MemorySpace>
FlowSpread flow_spread(const ExecSpace& space, const Particles<MemorySpace>& p, const Vec3 at_zero, const Vec3 shear) {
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

}  // namespace bagnold
