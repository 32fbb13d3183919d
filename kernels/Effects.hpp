#pragma once
// Compile-time description of what a scene simulates. The scene picks one Effects type once
// (src/engine/ForceDispatch.hpp); kernels use `if constexpr` on it, so an effect that is switched off
// costs nothing in the inner loop.
#include "Precision.hpp"

namespace bagnold {

// Where the tangential relative velocity and the torque take their lever arm.
enum class LeverArm {
  HalfDistance,  // the paper: (1/2)(w_i + w_j) x r_ij and tau_i = -(1/2) r_ij x F_t for equal grains;
                 // in general each centre's share r_ij R_i / (R_i + R_j) (a 2D base of 2d grains)
  Radius         // LAMMPS: (R_i w_i + R_j w_j) x n and tau_i = -R_i n x F_t
};

// How the elastic tangential displacement u_t is advanced each step.
enum class HistoryUpdate {
  Paper,  // Eq. (4): u += dt [v_t - (u . v_ij) r_ij / r^2]
  Lammps  // u += v_t dt, then projected onto the current tangent plane
};

template <int Dim_, bool Friction_, bool Rotation_, bool TangentialDamping_, LeverArm Lever_, HistoryUpdate Update_,
          bool Truncate_, Precision Precision_ = Precision::Double>
struct Effects {
  static_assert(Dim_ == 2 || Dim_ == 3, "dimension must be 2 or 3");
  static constexpr int dim = Dim_;
  static constexpr bool friction = Friction_;                     // tangential spring with history
  static constexpr bool rotation = Rotation_;                     // angular velocities and torques
  static constexpr bool tangential_damping = TangentialDamping_;  // gamma_t != 0
  static constexpr LeverArm lever = Lever_;
  static constexpr HistoryUpdate update = Update_;
  static constexpr bool truncate = Truncate_;  // proportional loading (true) or the paper's untruncated u_t
  static constexpr bool tangential = friction || tangential_damping;
  static constexpr Precision precision = Precision_;
  using Real = typename PrecisionTraits<Precision_>::Real;
  using Position = typename PrecisionTraits<Precision_>::Position;
  using Sum = typename PrecisionTraits<Precision_>::Sum;
};

}  // namespace bagnold
