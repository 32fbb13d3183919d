#pragma once
// Device-resident state of one simulation and the kernels the scene selected for it.
#include <functional>

#include "kernels/Box.hpp"
#include "kernels/ContactHistory.hpp"
#include "kernels/NeighborBuild.hpp"
#include "kernels/ContactSink.hpp"
#include "kernels/SkinFrame.hpp"
#include "kernels/SpatialSort.hpp"
#include "kernels/Vec3.hpp"
#include "engine/HaloExchange.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

// P: the precision the grains and the contact history are stored in (kernels/Precision.hpp).
template <class ExecSpace, Precision P = Precision::Double>
struct SimulationState {
  using memory_space = typename ExecSpace::memory_space;
  static constexpr Precision precision = P;
  ExecSpace space;
  Particles<memory_space, P> particles;
  NeighborList<memory_space, P> list;
  CellBins<memory_space> bins;
  HaloExchange<ExecSpace> halo;  // migration and ghosts: periodic images and neighbor ranks
  HistorySnapshot<memory_space, P> history;
  SortScratch<memory_space> sort_scratch;
  Box box;
  Vec3 gravity{0, 0, 0};
  double dt = 0;
  double skin = 0;
  double ghost_cut = 0;  // ghosts within this distance of a block's face: 2 R_max + skin
  FlowShift skin_shift;  // this step's mean-flow shift for the skin check (Simulation::step sets it)
  double inertia_factor = 0.4;
  bool flat_wall = false;  // a flat frictional wall under the pile (base.kind = "flat_wall")
  double wall_z = 0;
  // run.energy_budget: each owned grain's share of its contacts' energy terms in the last step
  // (empty without the budget)
  BudgetTerms<memory_space> budget_work;
};

// Forces, torques and u_t for every owned grain; with a sink, the contact stress too.
template <class ExecSpace>
using ForceKernel =
    std::function<void(bool advance_history, const ContactSink<typename ExecSpace::memory_space>* sink)>;

// The kernels of one time step, chosen once from the scene (compile-time effects inside).
template <class ExecSpace>
struct StepKernels {
  std::function<void()> half_kick;          // velocity-Verlet
  std::function<double()> drift;            // returns the skin check's largest squared displacement
  std::function<double()> kick_kick_drift;  // the last step's closing half-kick, half_kick and drift in one pass
  std::function<void()> start;              // Gear predictor-corrector
  std::function<void()> predict;
  std::function<void()> correct;
  std::function<void()> bin_and_build_list;
  ForceKernel<ExecSpace> forces;
};

template <class ExecSpace, Precision P>
StepKernels<ExecSpace> select_kernels(const Scene& scene, SimulationState<ExecSpace, P>& state);

}  // namespace bagnold
