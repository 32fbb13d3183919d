#pragma once
// The energy budget's terms: what one step of a contact does with energy, booked by the contact
// law (ContactLaws.hpp) and gathered per grain by the contact sink (ContactSink.hpp).
//
// Over a step, with u the stored u_t, u_s = u + dt v_t (the slip alone), u_a advanced (turned into
// the tangent plane as well) and u' capped, f and f_b the stiffness factor now and at the step's
// start, the tangential spring's energy changes by
//   1/2 f k_t |u'|^2 - 1/2 f_b k_t |u|^2 = Hertz + Turn + W_slip - Friction,
// Hertz = 1/2 k_t |u|^2 (f - f_b), Turn = 1/2 f k_t (|u_a|^2 - |u_s|^2), W_slip = 1/2 k_t (f_b u +
// f u') . v_t dt the spring's work on the slip (the trapezoid rule, as velocity-Verlet's two
// half-kicks apply the forces at both ends of a step), and Friction what the cap took: zero to
// O(dt^2) while a contact sticks, mu |F_n| |v_t| dt while it slides. Only W_slip, the dashpots and
// the normal spring are paid for by the grains' kinetic energy, so the budget
//   dKE + dE_elastic - W_gravity + losses - (Hertz + Turn) = 0
// holds to the integrator's error and fails if a force, a torque or the history update is wrong.
#include <Kokkos_Macros.hpp>

namespace bagnold {

namespace budget {
enum Term : int {
  NormalDamping = 0,  // f gamma_n m_eff v_n^2 dt: the normal dashpot's loss
  TangentialDamping,  // f gamma_t m_eff |v_t|^2 dt: the tangential dashpot's loss
  Friction,           // W_slip less the spring's own change: sliding at the Coulomb cap
  Opened,             // the elastic energy a contact held when it opened (u_t is reset): lost
  Hertz,              // 1/2 k_t |u|^2 (f - f_b): Model H's stiffness change under u_t, no work done
  Turn,               // 1/2 f k_t (|u_a|^2 - |u_s|^2): the change u_t's turn into the tangent plane makes
  ElasticBefore,      // the contact's elastic energy at the step's start (normal and tangential)
  ElasticAfter,       // and at its end
  Gravity,            // m g . v dt with the step's drift velocity: gravity's work (per grain)
  Count
};
constexpr int kContactTerms = Gravity;  // the terms a contact books
}  // namespace budget

// One contact's terms over one step, in the run's arithmetic R. The contact loop sets
// overlap_before, the overlap at the step's start (the geometry is the caller's: two spheres, or a
// grain and a flat wall); the law fills the terms.
template <class R>
struct ContactWork {
  R overlap_before = 0;
  R term[budget::kContactTerms] = {};
};

}  // namespace bagnold
