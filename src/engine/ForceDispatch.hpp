#pragma once
// Scene -> compile-time effects (the dimension included; the precision is the state's, chosen once
// by on_precision in src/engine/Simulation.hpp). Irrelevant switches are folded before instantiation
// (no friction: no history update variant; no tangential force: no rotation or lever arm), so only meaningful kernels
// are compiled. Each (execution space, model) pair is compiled in its own translation unit (see CMakeLists.txt) to keep
// builds parallel.
#include <type_traits>

#include "kernels/ContactForces.hpp"
#include "kernels/GearPredictorCorrector.hpp"
#include "kernels/VelocityVerlet.hpp"
#include "engine/SimulationState.hpp"

namespace bagnold {

namespace dispatch {

// The compile-time value carried by a std::integral_constant argument of a generic lambda.
template <class Constant>
inline constexpr auto value_of = std::decay_t<Constant>::value;

template <class F>
void on(bool b, F&& f) {
  if (b)
    f(std::true_type{});
  else
    f(std::false_type{});
}
template <class F>
void on_lever(LeverArm l, F&& f) {
  if (l == LeverArm::Radius)
    f(std::integral_constant<LeverArm, LeverArm::Radius>{});
  else
    f(std::integral_constant<LeverArm, LeverArm::HalfDistance>{});
}
template <class F>
void on_update(HistoryUpdate u, F&& f) {
  if (u == HistoryUpdate::Lammps)
    f(std::integral_constant<HistoryUpdate, HistoryUpdate::Lammps>{});
  else
    f(std::integral_constant<HistoryUpdate, HistoryUpdate::Paper>{});
}

// Calls run(Effects<...>{}) for the scene's effects.
template <int Dim, Precision P, class Run>
void with_effects(const ContactSettings& c, Run&& run) {
  constexpr LeverArm kAnyLever = LeverArm::Radius;
  constexpr HistoryUpdate kAnyUpdate = HistoryUpdate::Lammps;
  on(c.friction(), [&](auto friction) {
    on(c.tangential_damping(), [&](auto damping) {
      constexpr bool tangential = value_of<decltype(friction)> || value_of<decltype(damping)>;
      if constexpr (!tangential) {
        run(Effects<Dim, false, false, false, kAnyLever, kAnyUpdate, true, P>{});
      } else {
        on(c.spins(), [&](auto rotation) {
          auto with_lever = [&](auto lever) {
            if constexpr (!value_of<decltype(friction)>) {
              run(Effects<Dim, false, value_of<decltype(rotation)>, true, value_of<decltype(lever)>, kAnyUpdate, true,
                          P>{});
            } else {
              on_update(c.history_update, [&](auto update) {
                on(c.truncate_history, [&](auto truncate) {
                  run(Effects<Dim, true, value_of<decltype(rotation)>, value_of<decltype(damping)>,
                              value_of<decltype(lever)>, value_of<decltype(update)>, value_of<decltype(truncate)>,
                              P>{});
                });
              });
            }
          };
          if constexpr (value_of<decltype(rotation)>)
            on_lever(c.lever_arm, with_lever);
          else
            with_lever(std::integral_constant<LeverArm, kAnyLever>{});
        });
      }
    });
  });
}

inline SpringDashpotParameters parameters(const ContactSettings& c) {
  return {c.kn, c.gamma_n, c.kt(), c.gamma_t(), c.mu};
}

// The force kernel for one contact law; defined here, instantiated per (space, law). A non-null
// sink selects the variant that also accumulates the contact stress (sampling steps) or books the
// energy budget (every step of a scene that asks for it).
template <class ExecSpace, class Law, Precision P>
ForceKernel<ExecSpace> force_kernel(const Scene& scene, SimulationState<ExecSpace, P>& state) {
  using Sink = ContactSink<typename ExecSpace::memory_space>;
  ForceKernel<ExecSpace> kernel;
  const Law law{parameters(scene.contact)};
  SimulationState<ExecSpace, P>* s = &state;  // host-side closure; device lambdas copy Views only
  const bool wall = state.flat_wall;
  auto choose = [&](auto fx) {
    using Fx = std::decay_t<decltype(fx)>;
    kernel = [s, law, wall](bool advance_history, const Sink* sink) {
      if (sink) {
        compute_contact_forces<Fx>(s->space, law, s->particles, s->list, s->gravity, s->dt, advance_history, *sink);
        if (wall) add_wall_forces<Fx>(s->space, law, s->particles, s->wall_z, s->dt, advance_history, *sink);
      } else {
        compute_contact_forces<Fx>(s->space, law, s->particles, s->list, s->gravity, s->dt, advance_history);
        if (wall) add_wall_forces<Fx>(s->space, law, s->particles, s->wall_z, s->dt, advance_history);
      }
    };
  };
  if (scene.dimension == 2)
    with_effects<2, P>(scene.contact, choose);
  else
    with_effects<3, P>(scene.contact, choose);
  return kernel;
}

// Instantiated for every enabled execution space and precision, each law in a generated
// translation unit (src/engine/ForceDispatchInstance.cpp.in).
template <class ExecSpace, Precision P>
ForceKernel<ExecSpace> linear_force_kernel(const Scene& scene, SimulationState<ExecSpace, P>& state);
template <class ExecSpace, Precision P>
ForceKernel<ExecSpace> hertz_force_kernel(const Scene& scene, SimulationState<ExecSpace, P>& state);

}  // namespace dispatch

template <class ExecSpace, Precision P>
StepKernels<ExecSpace> select_kernels(const Scene& scene, SimulationState<ExecSpace, P>& state) {
  using M = typename ExecSpace::memory_space;
  StepKernels<ExecSpace> k;
  SimulationState<ExecSpace, P>* s = &state;
  auto with_dimension = [&](auto dim) {
    constexpr int Dim = dispatch::value_of<decltype(dim)>;
    dispatch::on(scene.contact.spins(), [&](auto rot) {
      {
        constexpr bool Rot = dispatch::value_of<decltype(rot)>;
        if (scene.run.integrator == Integrator::Gear) {
          using Gear = GearPredictorCorrector<Dim, Rot, M, P>;
          k.start = [s] { Gear(s->particles, s->dt, s->inertia_factor).start(s->space, s->particles.n_owned); };
          k.predict = [s] { Gear(s->particles, s->dt, s->inertia_factor).predict(s->space, s->particles.n_owned); };
          k.correct = [s] { Gear(s->particles, s->dt, s->inertia_factor).correct(s->space, s->particles.n_owned); };
        } else {
          using Verlet = VelocityVerlet<Dim, Rot, M, P>;
          k.half_kick = [s] {
            Verlet(s->particles, s->dt, s->inertia_factor).half_kick(s->space, s->particles.n_owned);
          };
          k.drift = [s] {
            return Verlet(s->particles, s->dt, s->inertia_factor, s->skin_shift).drift(s->space, s->particles.n_owned);
          };
          k.kick_kick_drift = [s] {
            return Verlet(s->particles, s->dt, s->inertia_factor, s->skin_shift)
                .kick_kick_drift(s->space, s->particles.n_owned);
          };
        }
      }
    });
    k.bin_and_build_list = [s] {
      bin_particles<Dim>(s->space, s->particles, s->ghost_cut, s->bins);
      const int longest = search_neighbor_rows<Dim>(s->space, s->particles, s->bins, s->skin, s->list);
      s->bins = CellBins<M>();  // remade at every build: freed before the rows are allocated (peak memory)
      compact_neighbor_rows(s->space, s->particles, longest, s->list);
    };
  };
  if (scene.dimension == 2)
    with_dimension(std::integral_constant<int, 2>{});
  else
    with_dimension(std::integral_constant<int, 3>{});
  k.forces = scene.contact.model == ContactModel::L ? dispatch::linear_force_kernel<ExecSpace, P>(scene, state)
                                                    : dispatch::hertz_force_kernel<ExecSpace, P>(scene, state);
  return k;
}

}  // namespace bagnold
