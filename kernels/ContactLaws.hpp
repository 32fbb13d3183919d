#pragma once
// The contact law of Silbert et al. 2001 (Eqs. 3-6), whole, in one small device-callable struct
// per model: the normal spring-dashpot, the tangential spring and damping, the history update of
// u_t and the Coulomb cap. The generic contact loop (ContactLoop.hpp, host/HalfListSweep.hpp) and
// the flat wall own neighbor access, history storage and accumulation; they call force() for one
// contact, or for a pack of W contacts at once (R a Pack of lanes, kernels/Pack.hpp).
//
// A new model is a struct with the same force() (say, with a cohesive term in its normal part),
// named in engine/ForceDispatch.hpp; ARCHITECTURE.md lists the steps.
#include "Effects.hpp"
#include "EnergyBudget.hpp"
#include "Pack.hpp"
#include "Vec3.hpp"

namespace bagnold {

struct SpringDashpotParameters {
  double kn = 0;       // normal stiffness
  double gamma_n = 0;  // normal damping rate
  double kt = 0;       // tangential stiffness
  double gamma_t = 0;  // tangential damping rate
  double mu = 0;       // friction coefficient
};

// Model L: f(delta/d) = 1.
struct LinearStiffness {
  static constexpr double energy_fraction = 0.5;  // the spring's energy: 1/2 k_n delta^2
  template <class R>
  static KOKKOS_FORCEINLINE_FUNCTION R scale(R /*overlap*/, R /*d_eff*/) {
    return R(1);
  }
};

// Model H: f(delta/d) = sqrt(delta/d), with d the harmonic mean of the two diameters (equal to d
// for a monodisperse pile, and the Hertz reduced radius 4 R_i R_j/(R_i+R_j) in general).
struct HertzStiffness {
  static constexpr double energy_fraction = 0.4;  // integral of k_n x sqrt(x/d) dx: 2/5 f k_n delta^2
  template <class R>
  static KOKKOS_FORCEINLINE_FUNCTION R scale(R overlap, R d_eff) {
    return square_root(overlap / d_eff);
  }
};

// F_n = f (k_n delta n - gamma_n m_eff v_n) and F_t = -f (k_t u_t + gamma_t m_eff v_t), with
// |F_t| <= mu |F_n|; torques from F_t about each centre.
template <class Stiffness>
struct SpringDashpot {
  SpringDashpotParameters p;

  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R scale(R overlap, R d_eff) const {
    return Stiffness::scale(overlap, d_eff);
  }

  // The normal spring's elastic energy at this overlap (f = scale(overlap)).
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R normal_energy(R f, R overlap) const {
    return R(Stiffness::energy_fraction) * f * R(p.kn) * overlap * overlap;
  }

  // Normal force along n (positive pushes i away from j), in the arithmetic R of the run's precision.
  template <class R>
  KOKKOS_FORCEINLINE_FUNCTION R normal(R f, R overlap, R vn, R meff) const {
    return f * (R(p.kn) * overlap - R(p.gamma_n) * meff * vn);
  }

  // u_t over one step: Eq. (4), u += dt [v_t - (u . v_ij) r_ij / r^2], or LAMMPS's
  // u += v_t dt projected onto the present tangent plane.
  template <class Fx, class R>
  KOKKOS_FORCEINLINE_FUNCTION void advance_history(Vec3T<R>& u, Vec3T<R> vt, Vec3T<R> vij, Vec3T<R> n, R rinv,
                                                   R dt) const {
    if constexpr (Fx::update == HistoryUpdate::Lammps) {
      u += dt * vt;
      u -= dot(u, n) * n;
    } else {
      u += dt * (vt - (dot(u, vij) * rinv) * n);
    }
  }

  // The tangential force before the cap: the spring on u_t (friction) and the damping on v_t.
  template <class Fx, class R>
  KOKKOS_FORCEINLINE_FUNCTION Vec3T<R> tangential(R f, Vec3T<R> u, Vec3T<R> vt, R meff) const {
    Vec3T<R> ft{0, 0, 0};
    if constexpr (Fx::friction) ft = -(f * R(p.kt)) * u;
    if constexpr (Fx::tangential_damping) ft -= (f * R(p.gamma_t) * meff) * vt;
    return ft;
  }

  // Coulomb: |F_t| <= mu |F_n|, F_n including its damping part. With truncation (proportional
  // loading) u_t shrinks so that the spring and damping parts give the capped force.
  // SelectCap: by selects instead of a branch (the host's packed pass, where it measured faster;
  // required for a pack of lanes).
  template <class Fx, bool SelectCap, class R>
  KOKKOS_FORCEINLINE_FUNCTION void coulomb_cap(R fn, Vec3T<R> vt, R meff, Vec3T<R>& ft, Vec3T<R>& u) const {
    const R ft2 = norm2(ft);
    const R ft_max = R(p.mu) * absolute(fn);
    const auto slides = ft2 > ft_max * ft_max;
    if (!SelectCap && !any(slides))
      return;  // (with SelectCap every contact computes the ratio; selects keep a sticking one's values)
    const R ratio = choose(slides, ft_max / square_root(ft2), R(1));
    if constexpr (Fx::friction && Fx::truncate) {
      if constexpr (Fx::tangential_damping) {
        const R kt = R(p.kt), gamma_t = R(p.gamma_t);
        const Vec3T<R> damping_part = (gamma_t * meff / kt) * vt;
        const Vec3T<R> capped = ratio * (u + damping_part) - damping_part;
        u = choose(slides, capped, u);
      } else {
        const Vec3T<R> capped = ratio * u;
        u = choose(slides, capped, u);
      }
    }
    const Vec3T<R> ft_capped = ratio * ft;
    ft = choose(slides, ft_capped, ft);
  }

  // Force and torque of one contact on particle i, with u_t advanced in place; torque_j is the
  // torque the same contact puts on j (a half list adds it there; dead code otherwise).
  // del = x_i - x_j, vij = v_i - v_j; meff per the paper (a moving grain's mass against a frozen
  // one). d_eff is the diameter in the Hertz factor: 4 R_i R_j/(R_i + R_j) for two grains, 4 R_i
  // against a flat wall (rj = 0 there). With Book, the step's energy terms go to *work
  // (EnergyBudget.hpp; its overlap_before given).
  template <class Fx, bool SelectCap, bool Book = false, class R>
  KOKKOS_FORCEINLINE_FUNCTION void force(Vec3T<R> del, R rsq, R ri, R rj, R d_eff, Vec3T<R> vij, Vec3T<R> wi,
                                         Vec3T<R> wj, R meff, R dt, bool advance, Vec3T<R>& u, Vec3T<R>& f_i,
                                         Vec3T<R>& torque_i, Vec3T<R>& torque_j, ContactWork<R>* work = nullptr) const {
    const R r = square_root(rsq);
    const R rinv = R(1) / r;
    const Vec3T<R> n = del * rinv;
    const R overlap = ri + rj - r;
    const R f = scale(overlap, d_eff);
    const R vn = dot(vij, n);
    const R fn = normal(f, overlap, vn, meff);
    f_i = fn * n;
    torque_i = Vec3T<R>{0, 0, 0};
    torque_j = Vec3T<R>{0, 0, 0};
    R f_before = R(0);
    if constexpr (Book) {  // (by selects: R may be a pack of lanes)
      const auto touched = work->overlap_before > R(0);
      const R ob = choose(touched, work->overlap_before, R(0));
      f_before = choose(touched, scale(ob, d_eff), R(0));
      work->term[budget::NormalDamping] = f * R(p.gamma_n) * meff * vn * vn * dt;
      work->term[budget::ElasticBefore] = normal_energy(f_before, ob);
      work->term[budget::ElasticAfter] = normal_energy(f, overlap);
    }
    if constexpr (!Fx::tangential) return;
    // The paper's r_ij/2, generalised to unequal grains as each centre's share of r_ij up to the
    // contact point (exactly r/2 for equal ones; R_i to within the overlap in general).
    const R arm_i = (Fx::lever == LeverArm::Radius) ? ri : r * (ri / (ri + rj));
    const R arm_j = (Fx::lever == LeverArm::Radius) ? rj : r * (rj / (ri + rj));
    Vec3T<R> vt = vij - vn * n;
    if constexpr (Fx::rotation) vt -= cross(arm_i * wi + arm_j * wj, n);
    [[maybe_unused]] const Vec3T<R> u_before = u;
    if constexpr (Fx::friction)
      if (advance) advance_history<Fx>(u, vt, vij, n, rinv, dt);
    [[maybe_unused]] const Vec3T<R> u_advanced = u;
    Vec3T<R> ft = tangential<Fx>(f, u, vt, meff);
    coulomb_cap<Fx, SelectCap>(fn, vt, meff, ft, u);
    f_i += ft;
    if constexpr (Fx::rotation) {
      const Vec3T<R> n_x_ft = cross(n, ft);  // j sees -n and -F_t: the same product
      torque_i = -arm_i * n_x_ft;
      torque_j = -arm_j * n_x_ft;
    }
    if constexpr (Book) {
      // (with truncation the capped force is -f k_t u_t - f gamma_t m_eff v_t, the dashpot's part in full)
      if constexpr (Fx::tangential_damping)
        work->term[budget::TangentialDamping] = f * R(p.gamma_t) * meff * norm2(vt) * dt;
      if constexpr (Fx::friction) {
        const R kt = R(p.kt);
        const Vec3T<R> u_slipped = u_before + dt * vt;
        const R turn = R(0.5) * kt * f * (norm2(u_advanced) - norm2(u_slipped));
        // the spring's work on the slip, by the trapezoid rule as velocity-Verlet's kicks take it
        const R spring_work = R(0.5) * kt * dot(f_before * u_before + f * u, vt) * dt;
        work->term[budget::Hertz] = R(0.5) * kt * norm2(u_before) * (f - f_before);
        work->term[budget::Turn] = turn;
        work->term[budget::Friction] = spring_work - (R(0.5) * kt * f * (norm2(u) - norm2(u_before)) - turn);
        work->term[budget::ElasticBefore] += R(0.5) * kt * f_before * norm2(u_before);
        work->term[budget::ElasticAfter] += R(0.5) * kt * f * norm2(u);
      }
    }
  }

  // The energy a contact held at the end of the last step, lost as it opens (its u_t is reset):
  // its overlap then was overlap_before.
  template <class Fx, class R>
  KOKKOS_FORCEINLINE_FUNCTION R opened_energy(R overlap_before, R d_eff, Vec3T<R> u) const {
    if (!(overlap_before > R(0))) return R(0);
    const R f = scale(overlap_before, d_eff);
    R e = normal_energy(f, overlap_before);
    if constexpr (Fx::friction) e += R(0.5) * R(p.kt) * f * norm2(u);
    return e;
  }
};

using LinearSpringDashpot = SpringDashpot<LinearStiffness>;  // Model L
using HertzSpringDashpot = SpringDashpot<HertzStiffness>;    // Model H

// One contact through the scene's law, in the run's arithmetic R = Fx::Real (kernels/Precision.hpp)
// or a pack of lanes: what every contact loop calls.
// With Book, also the step's energy terms (work->overlap_before given).
template <class Fx, bool SelectCap = false, bool Book = false, class Law, class R = typename Fx::Real>
KOKKOS_FORCEINLINE_FUNCTION void contact_force(const Law& law, Vec3T<R> del, R rsq, R ri, R rj, R d_eff, Vec3T<R> vij,
                                               Vec3T<R> wi, Vec3T<R> wj, R meff, R dt, bool advance_history,
                                               Vec3T<R>& u, Vec3T<R>& force, Vec3T<R>& torque, Vec3T<R>& torque_j,
                                               ContactWork<R>* work = nullptr) {
  law.template force<Fx, SelectCap, Book>(del, rsq, ri, rj, d_eff, vij, wi, wj, meff, dt, advance_history, u, force,
                                          torque, torque_j, work);
}

}  // namespace bagnold
