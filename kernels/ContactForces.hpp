#pragma once
// The generic contact loop: neighbor access, contact history and accumulation for any contact
// law and any compile-time set of effects. One row per owned particle; no atomics.
#include "ContactLaws.hpp"
#include "Effects.hpp"
#include "NeighborList.hpp"
#include "Particles.hpp"
#include "Profiles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// Force and torque of one contact on particle i, with the history u advanced in place.
// del = x_i - x_j, vij = v_i - v_j; meff per the paper (moving particle's mass against a frozen one).
// d_eff is the diameter in the Hertz factor sqrt(delta/d_eff): 4 R_i R_j/(R_i + R_j) for two
// grains (d for equal ones), 4 R_i against a flat wall (rj = 0 there).
template <class Fx, class Law>
KOKKOS_INLINE_FUNCTION void contact_force(const Law& law, Vec3 del, double rsq, double ri, double rj, double d_eff,
                                          Vec3 vij, Vec3 wi, Vec3 wj, double meff, double dt,
                                          bool advance_history, Vec3& u, Vec3& force, Vec3& torque) {
  const double r = square_root(rsq);
  const double rinv = 1.0 / r;
  const Vec3 n = del * rinv;
  const double overlap = ri + rj - r;
  const double f = law.scale(overlap, d_eff);
  const double vn = dot(vij, n);
  const double fn = law.normal(f, overlap, vn, meff);
  force = fn * n;
  torque = Vec3{0.0, 0.0, 0.0};
  if constexpr (Fx::tangential) {
    // The paper's r_ij/2, generalised to unequal grains as each centre's share of r_ij up to the
    // contact point (exactly r/2 for equal ones; R_i to within the overlap in general).
    const double arm_i = (Fx::lever == LeverArm::Radius) ? ri : r * (ri / (ri + rj));
    const double arm_j = (Fx::lever == LeverArm::Radius) ? rj : r * (rj / (ri + rj));
    Vec3 vt = vij - vn * n;
    if constexpr (Fx::rotation) vt -= cross(arm_i * wi + arm_j * wj, n);

    Vec3 ft{0.0, 0.0, 0.0};
    if constexpr (Fx::friction) {
      if (advance_history) {
        if constexpr (Fx::update == HistoryUpdate::Lammps) {
          u += dt * vt;
          u -= dot(u, n) * n;
        } else {
          u += dt * (vt - (dot(u, vij) * rinv) * n);
        }
      }
      ft = -(f * law.p.kt) * u;
    }
    if constexpr (Fx::tangential_damping) ft -= (f * law.p.gamma_t * meff) * vt;

    // Coulomb: |F_t| <= mu |F_n|, F_n including its damping part.
    const double ft2 = norm2(ft);
    const double ft_max = law.p.mu * Kokkos::Experimental::fabs(fn);
    if (ft2 > ft_max * ft_max) {
      const double ratio = ft_max / square_root(ft2);
      if constexpr (Fx::friction && Fx::truncate) {
        // proportional loading: shrink u_t so that the spring and damping parts give the capped force
        if constexpr (Fx::tangential_damping) {
          const Vec3 damping_part = (law.p.gamma_t * meff / law.p.kt) * vt;
          u = ratio * (u + damping_part) - damping_part;
        } else {
          u = ratio * u;
        }
      }
      ft = ratio * ft;
    }
    force += ft;
    if constexpr (Fx::rotation) torque = -arm_i * cross(n, ft);
  }
}

// F_i = m_i g + sum_j F_ij and tau_i = sum_j tau_ij for every owned particle; frozen ones get zero.
// A StressSink (on sampling steps of a scene that asks for stress) also receives each contact's
// branch vector and force: half of it from each row of a moving pair (the full list holds both),
// all of it against a frozen grain (whose row is empty). The default NoStress costs nothing.
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoStress>
void compute_contact_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace>& p,
                            const NeighborList<MemorySpace>& list, Vec3 gravity, double dt,
                            bool advance_history, const Sink& sink = Sink{}) {
  const auto x = p.x;
  const auto v = p.v;
  const auto omega = p.omega;
  const auto force = p.force;
  const auto torque = p.torque;
  const auto radius = p.radius;
  const auto mass = p.mass;
  const auto frozen = p.frozen;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  const auto shear = list.shear;

  Kokkos::parallel_for(
      "ContactForces::compute", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i) {
        if (frozen(i)) {
          store(force, i, Vec3{0.0, 0.0, 0.0});
          store(torque, i, Vec3{0.0, 0.0, 0.0});
          return;
        }
        const Vec3 xi = load(x, i);
        const Vec3 vi = load(v, i);
        const Vec3 wi = Fx::rotation ? load(omega, i) : Vec3{0.0, 0.0, 0.0};
        const double ri = radius(i);
        const double mi = mass(i);
        Vec3 fi{0.0, 0.0, 0.0};
        Vec3 ti{0.0, 0.0, 0.0};
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = partners(s);
          const Vec3 del = xi - load(x, j);
          const double rsq = norm2(del);
          const double radsum = ri + radius(j);
          // Plain `if` on compile-time constants here: nvcc rejects a first capture inside
          // `if constexpr` in an extended lambda; the dead branch is removed all the same.
          if (rsq >= radsum * radsum) {
            if (Fx::friction) store(shear, s, Vec3{0.0, 0.0, 0.0});  // contact open
            continue;
          }
          const double mj = mass(j);
          const double meff = frozen(j) ? mi : mi * mj / (mi + mj);
          Vec3 u = Fx::friction ? load(shear, s) : Vec3{0.0, 0.0, 0.0};
          Vec3 fij, tij;
          const double rj = radius(j);
          contact_force<Fx>(law, del, rsq, ri, rj, 4.0 * ri * rj / (ri + rj), vi - load(v, j), wi,
                            Fx::rotation ? load(omega, j) : Vec3{0.0, 0.0, 0.0}, meff, dt,
                            advance_history, u, fij, tij);
          if (Fx::friction) store(shear, s, u);
          if (Sink::active) sink.contact(xi, del, fij, frozen(j) ? 1.0 : 0.5);
          fi += fij;
          ti += tij;
        }
        store(force, i, fi + mi * gravity);
        store(torque, i, ti);
      });
}

// A flat frictional wall at z = wall_z under every owned grain: the same contact law and effects
// against a partner that never moves, with the lever arm R_i (the paper's r_ij/2 is R only for
// two equal grains) and u_t kept per grain. Runs after compute_contact_forces and adds to it.
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoStress>
void add_wall_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace>& p, double wall_z,
                     double dt, bool advance_history, const Sink& sink = Sink{}) {
  using WallFx = Effects<Fx::dim, Fx::friction, Fx::rotation, Fx::tangential_damping, LeverArm::Radius, Fx::update,
                         Fx::truncate>;
  const auto x = p.x;
  const auto v = p.v;
  const auto omega = p.omega;
  const auto force = p.force;
  const auto torque = p.torque;
  const auto radius = p.radius;
  const auto mass = p.mass;
  const auto frozen = p.frozen;
  const auto shear = p.wall_shear;
  Kokkos::parallel_for(
      "WallForces::compute", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), KOKKOS_LAMBDA(const int i) {
        if (frozen(i)) return;
        const double ri = radius(i);
        // a grain that got below the wall is still pushed up, along +z
        const double above = x(i, 2) - wall_z;
        const double dz = above > 1e-9 * ri ? above : 1e-9 * ri;
        if (dz >= ri) {
          if (WallFx::friction) store(shear, i, Vec3{0.0, 0.0, 0.0});  // contact open
          return;
        }
        Vec3 u = WallFx::friction ? load(shear, i) : Vec3{0.0, 0.0, 0.0};
        Vec3 f, t;
        contact_force<WallFx>(law, Vec3{0.0, 0.0, dz}, dz * dz, ri, 0.0, 4.0 * ri, load(v, i),
                              WallFx::rotation ? load(omega, i) : Vec3{0.0, 0.0, 0.0}, Vec3{0.0, 0.0, 0.0}, mass(i), dt,
                              advance_history, u, f, t);
        if (WallFx::friction) store(shear, i, u);
        if (Sink::active) sink.contact(load(x, i), Vec3{0.0, 0.0, dz}, f, 1.0);
        store(force, i, load(force, i) + f);
        if (WallFx::rotation) store(torque, i, load(torque, i) + t);
      });
}

}  // namespace bagnold
