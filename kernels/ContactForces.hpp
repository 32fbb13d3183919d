#pragma once
// Contact forces for one step: the scene's law (ContactLaws.hpp) over the neighbor list, by the
// portable loop (ContactLoop.hpp) or, for a half list on the host, by its sweep
// (host/HalfListSweep.hpp).
#include "ContactLoop.hpp"
#include "host/HalfListSweep.hpp"

namespace bagnold {

// F_i = m_i g + sum_j F_ij and tau_i = sum_j tau_ij for every owned particle; frozen ones get zero.
// A ContactSink (on sampling steps of a scene that asks for stress, and on every step of one with
// the energy budget) also receives each contact's branch vector, force and energy terms: half of
// them from each row of a pair that two rows hold, all of them otherwise. The default NoSink costs
// nothing. A half list needs a host backend (Simulation
// refuses it elsewhere).
template <class Fx, class Law, class ExecSpace, class MemorySpace, class Sink = NoSink, Precision P>
void compute_contact_forces(const ExecSpace& space, const Law& law, const Particles<MemorySpace, P>& p,
                            const NeighborList<MemorySpace, P>& list, Vec3 gravity, double dt, bool advance_history,
                            const Sink& sink = Sink{}) {
  auto rows = detail::contact_loop<Fx>(law, p, list, gravity, dt, advance_history, sink);
  if constexpr (Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible) {
    if (list.half) return detail::compute_half_list_forces(space, rows, list);
  }
  rows.half = false;  // (a half list never reaches a device backend: Simulation refuses it)
  Kokkos::parallel_for("ContactForces::compute", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), rows);
}

}  // namespace bagnold
