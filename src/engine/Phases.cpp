#include "engine/Simulation.hpp"

namespace bagnold {

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::HalfKick: return "half_kick";
    case Phase::Drift: return "drift";
    case Phase::Predict: return "predict";
    case Phase::Correct: return "correct";
    case Phase::Ghosts: return "ghosts";
    case Phase::Neighbors: return "neighbors";
    case Phase::Forces: return "forces";
    case Phase::Sampling: return "sampling";
    case Phase::KickKickDrift: return "kick_kick_drift";
    default: return "?";
  }
}

}  // namespace bagnold
