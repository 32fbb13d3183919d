#pragma once
// Velocity-Verlet for translation and rotation (LAMMPS fix nve/sphere arithmetic): a functor
// with one tag per phase. Frozen particles never move. In 2D only x, z and the spin about y move.
// Velocities and spins are advanced in the precision's Real, positions in its Position type
// (kernels/Precision.hpp); in double precision this is exactly LAMMPS's arithmetic.
#include "Particles.hpp"
#include "Precision.hpp"

namespace bagnold {

template <int Dim, bool Rotation, class MemorySpace, Precision P = Precision::Double>
struct VelocityVerlet {
  using R = typename PrecisionTraits<P>::Real;
  using X = typename PrecisionTraits<P>::Position;
  struct HalfKick {};
  struct Drift {};
  struct KickKickDrift {};

  typename Particles<MemorySpace>::Vec3View x, v, omega, force, torque, x_at_build;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  double dt = 0;
  double half_dt = 0;
  double half_dt_over_inertia_factor = 0;  // I = inertia_factor m R^2 (2/5 for spheres)

  VelocityVerlet(const Particles<MemorySpace>& p, double dt_, double inertia_factor)
      : x(p.x), v(p.v), omega(p.omega), force(p.force), torque(p.torque), x_at_build(p.x_at_build), radius(p.radius),
        mass(p.mass), frozen(p.frozen), dt(dt_), half_dt(0.5 * dt_),
        half_dt_over_inertia_factor(0.5 * dt_ / inertia_factor) {}

  // The arithmetic of one grain, shared by the per-grain operators and the host's block pass.
  // The step's constants come as arguments and values in and out as numbers, so that a caller
  // can keep them in registers: read back from the Views or the functor, they are reloaded
  // after every store of a double (which may alias any double).
  KOKKOS_FORCEINLINE_FUNCTION R kick_factor(const int i, const R kick_dt) const { return kick_dt / R(mass(i)); }
  KOKKOS_FORCEINLINE_FUNCTION R spin_factor(const int i, const R kick_dt_rot) const {
    return kick_dt_rot / (R(radius(i)) * R(radius(i)) * R(mass(i)));
  }
  // a velocity or spin component after a half-kick, in R and stored as double: a second kick
  // reads back exactly what the first stored, for either R
  KOKKOS_FORCEINLINE_FUNCTION static double kicked(const double v, const R factor, const R f) {
    return R(v) + factor * f;
  }
  KOKKOS_FORCEINLINE_FUNCTION static double drifted(const double x, const X drift_dt, const double v) {
    return X(x) + drift_dt * X(v);
  }
  // The skin check while x is in hand (one pass instead of two): the largest squared distance
  // from the last neighbor build. A NaN position must not hide from the maximum, so it counts
  // as 1e300 (Simulation::step then stops on it).
  KOKKOS_FORCEINLINE_FUNCTION void note_displacement(const int i, const double xi[3], double& moved2) const {
    const double d0 = xi[0] - x_at_build(i, 0), d1 = xi[1] - x_at_build(i, 1), d2 = xi[2] - x_at_build(i, 2);
    double r2 = d0 * d0 + d1 * d1 + d2 * d2;
    if (!(r2 == r2)) r2 = 1e300;
    moved2 = r2 > moved2 ? r2 : moved2;
  }

  KOKKOS_INLINE_FUNCTION void kick(const int i) const {
    const R dtfm = kick_factor(i, R(half_dt));
    for (int d = 0; d < 3; ++d)
      if (Dim == 3 || d != 1) v(i, d) = kicked(v(i, d), dtfm, R(force(i, d)));  // (2D: x, z and the spin about y move)
    if constexpr (Rotation) {
      const R dtirotate = spin_factor(i, R(half_dt_over_inertia_factor));
      for (int d = 0; d < 3; ++d)
        if (Dim == 3 || d == 1) omega(i, d) = kicked(omega(i, d), dtirotate, R(torque(i, d)));
    }
  }

  KOKKOS_INLINE_FUNCTION void move(const int i, double& moved2) const {
    const X drift_dt = X(dt);
    double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
    for (int d = 0; d < 3; ++d)
      if (Dim == 3 || d != 1) x(i, d) = xi[d] = drifted(xi[d], drift_dt, v(i, d));
    note_displacement(i, xi, moved2);
  }

  KOKKOS_INLINE_FUNCTION void operator()(HalfKick, const int i) const {
    if (!frozen(i)) kick(i);
  }
  KOKKOS_INLINE_FUNCTION void operator()(Drift, const int i, double& moved2) const {
    if (!frozen(i)) move(i, moved2);
  }
  // The closing half-kick of the last step, this step's opening one (the same forces) and the
  // drift, in one pass over the grains instead of three: the same arithmetic in the same order.
  KOKKOS_INLINE_FUNCTION void operator()(KickKickDrift, const int i, double& moved2) const {
    if (frozen(i)) return;
    kick(i);
    kick(i);
    move(i, moved2);
  }

  template <class ExecSpace>
  void half_kick(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("VelocityVerlet::half_kick", Kokkos::RangePolicy<ExecSpace, HalfKick>(space, 0, n_owned), *this);
  }
  // x += dt v; returns the largest squared displacement of a moving grain since the last build
  template <class ExecSpace>
  double drift(const ExecSpace& space, int n_owned) const {
    double moved2 = 0;
    Kokkos::parallel_reduce("VelocityVerlet::drift", Kokkos::RangePolicy<ExecSpace, Drift>(space, 0, n_owned), *this,
                            Kokkos::Max<double>(moved2));
    return moved2;
  }
  // Host backends: the same pass over a block of grains with the step's constants, each grain's
  // two factors and the running maximum in locals. Called per grain, the kernel reloaded dt
  // from the functor after every store (a double store may alias a double member), divided
  // four times instead of twice, and kept the maximum in memory.
  struct KickKickDriftBlock {};
  static constexpr int block = 256;
  int n_grains = 0;  // of the call (the block operator's range)

  void operator()(KickKickDriftBlock, const int b, double& moved2) const {
    const int first = b * block;
    const int last = first + block < n_grains ? first + block : n_grains;
    const R kick_dt = R(half_dt), kick_dt_rot = R(half_dt_over_inertia_factor);
    const X drift_dt = X(dt);
    double largest = moved2;
    for (int i = first; i < last; ++i) {
      if (frozen(i)) continue;
      const R dtfm = kick_factor(i, kick_dt);
      double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
      for (int d = 0; d < 3; ++d) {
        if (Dim == 2 && d == 1) continue;  // (2D: x, z and the spin about y move)
        const R f = R(force(i, d));
        const double vi = kicked(kicked(v(i, d), dtfm, f), dtfm, f);
        v(i, d) = vi;
        x(i, d) = xi[d] = drifted(xi[d], drift_dt, vi);
      }
      if constexpr (Rotation) {
        const R dtirotate = spin_factor(i, kick_dt_rot);
        for (int d = 0; d < 3; ++d) {
          if (Dim == 2 && d != 1) continue;
          const R t = R(torque(i, d));
          omega(i, d) = kicked(kicked(omega(i, d), dtirotate, t), dtirotate, t);
        }
      }
      note_displacement(i, xi, largest);
    }
    moved2 = largest;
  }

  // the last step's closing half-kick, then half_kick and drift: returns what drift returns
  template <class ExecSpace>
  double kick_kick_drift(const ExecSpace& space, int n_owned) const {
    double moved2 = 0;
    if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible) {
      VelocityVerlet blocks = *this;
      blocks.n_grains = n_owned;
      Kokkos::parallel_reduce("VelocityVerlet::kick_kick_drift",
                              Kokkos::RangePolicy<ExecSpace, KickKickDriftBlock>(space, 0, (n_owned + block - 1) / block),
                              blocks, Kokkos::Max<double>(moved2));
    } else {
      Kokkos::parallel_reduce("VelocityVerlet::kick_kick_drift", Kokkos::RangePolicy<ExecSpace, KickKickDrift>(space, 0, n_owned),
                              *this, Kokkos::Max<double>(moved2));
    }
    return moved2;
  }
};

}  // namespace bagnold
