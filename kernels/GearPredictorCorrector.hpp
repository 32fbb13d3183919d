#pragma once
// Third-order Gear predictor-corrector (Allen & Tildesley 1987, sec. 3.2), the paper's
// integrator. Translation carries x, x', x'', x''' (four values, a second-order equation);
// spin carries w, w', w'' (three values, a first-order equation). A step predicts every value by
// its Taylor series, the forces are evaluated at the predicted positions and velocities (so
// the damping sees v_p), and the difference between the new and the predicted acceleration
// corrects each value with Gear's coefficients, here written in unscaled variables:
//   translation (1/6, 5/6, 1, 1/3): x += dt^2/12 da, v += 5 dt/12 da, a += da, j += da/dt
//   spin        (5/12, 1, 1/2):     w += 5 dt/12 dw', w' += dw', w'' += dw'/dt
// Frozen particles never move. In 2D only x, z and the spin about y move.
#include "IntegratorViews.hpp"

namespace bagnold {

template <int Dim, bool Rotation, class MemorySpace, Precision P = Precision::Double>
struct GearPredictorCorrector : IntegratorViews<MemorySpace, P> {
  BAGNOLD_INTEGRATOR_VIEWS(MemorySpace, P);
  struct Start {};  // the phases' tags
  struct Predict {};
  struct Correct {};

  typename Grains::RealView acc, jerk, spin_acc, spin_jerk;  // the higher derivatives
  double inertia_factor = 0.4;

  GearPredictorCorrector(const Grains& p, double dt_, double inertia_factor_)
      : Views(p, dt_),
        acc(p.acceleration),
        jerk(p.jerk),
        spin_acc(p.spin_acceleration),
        spin_jerk(p.spin_jerk),
        inertia_factor(inertia_factor_) {}

  KOKKOS_INLINE_FUNCTION static constexpr int translated(int k) {
    return Dim == 3 ? k : 2 * k;
  }  // the moving components: x, z in 2D
  static constexpr int n_translated = Dim == 3 ? 3 : 2;
  KOKKOS_INLINE_FUNCTION static constexpr int spun(int k) { return Dim == 3 ? k : 1; }  // the spin about y in 2D
  static constexpr int n_spun = Dim == 3 ? 3 : 1;

  KOKKOS_INLINE_FUNCTION double inverse_inertia(int i) const {
    return 1.0 / (inertia_factor * mass(i) * radius(i) * radius(i));
  }

  // The derivatives at the first step: x'' from the set-up forces, x''' = 0.
  KOKKOS_INLINE_FUNCTION void operator()(Start, const int i) const {
    for (int d = 0; d < 3; ++d) acc(i, d) = jerk(i, d) = spin_acc(i, d) = spin_jerk(i, d) = 0.0;
    if (frozen(i)) return;
    for (int k = 0; k < n_translated; ++k) acc(i, translated(k)) = R(force(i, translated(k))) / R(mass(i));
    if constexpr (Rotation)
      for (int k = 0; k < n_spun; ++k) spin_acc(i, spun(k)) = R(torque(i, spun(k))) * R(inverse_inertia(i));
  }

  KOKKOS_INLINE_FUNCTION void operator()(Predict, const int i) const {
    if (frozen(i)) return;
    const R h = R(dt), h2 = R(0.5 * dt * dt), h3 = R(dt * dt * dt / 6.0);
    for (int k = 0; k < n_translated; ++k) {
      const int d = translated(k);
      const R a = R(acc(i, d)), j = R(jerk(i, d));
      x(i, d) = X(x(i, d)) + X(h * R(v(i, d)) + h2 * a + h3 * j);
      v(i, d) = R(v(i, d)) + h * a + h2 * j;
      acc(i, d) = a + h * j;
    }
    if constexpr (Rotation)
      for (int k = 0; k < n_spun; ++k) {
        const int d = spun(k);
        const R a = R(spin_acc(i, d)), j = R(spin_jerk(i, d));
        omega(i, d) = R(omega(i, d)) + h * a + h2 * j;
        spin_acc(i, d) = a + h * j;
      }
  }

  KOKKOS_INLINE_FUNCTION void operator()(Correct, const int i) const {
    if (frozen(i)) return;
    const R inv_h = R(1.0 / dt);
    const R c_x = R(dt * dt / 12.0), c_v = R(5.0 * dt / 12.0);
    for (int k = 0; k < n_translated; ++k) {
      const int d = translated(k);
      const R da = R(force(i, d)) / R(mass(i)) - R(acc(i, d));
      x(i, d) = X(x(i, d)) + X(c_x * da);
      v(i, d) = R(v(i, d)) + c_v * da;
      acc(i, d) = R(acc(i, d)) + da;
      jerk(i, d) = R(jerk(i, d)) + da * inv_h;
    }
    if constexpr (Rotation)
      for (int k = 0; k < n_spun; ++k) {
        const int d = spun(k);
        const R dw = R(torque(i, d)) * R(inverse_inertia(i)) - R(spin_acc(i, d));
        omega(i, d) = R(omega(i, d)) + c_v * dw;
        spin_acc(i, d) = R(spin_acc(i, d)) + dw;
        spin_jerk(i, d) = R(spin_jerk(i, d)) + dw * inv_h;
      }
  }

  template <class ExecSpace>
  void start(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("Gear::start", Kokkos::RangePolicy<ExecSpace, Start>(space, 0, n_owned), *this);
  }
  template <class ExecSpace>
  void predict(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("Gear::predict", Kokkos::RangePolicy<ExecSpace, Predict>(space, 0, n_owned), *this);
  }
  template <class ExecSpace>
  void correct(const ExecSpace& space, int n_owned) const {
    Kokkos::parallel_for("Gear::correct", Kokkos::RangePolicy<ExecSpace, Correct>(space, 0, n_owned), *this);
  }
};

}  // namespace bagnold
