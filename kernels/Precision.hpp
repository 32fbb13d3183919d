#pragma once
// Floating-point precision of a run, a compile-time choice like the physical effects.
//
//   double: every operation in double.
//   mixed:  contact arithmetic, velocities, spins, forces and u_t in float; positions kept and
//           advanced in double, and each pair's branch vector x_i - x_j formed in double before it
//           is rounded (relative coordinates), so a long box costs no resolution; per-grain force
//           sums accumulate in double.
//   float:  everything in float, positions included, so a grain at x = 1000 d is resolved to
//           about 6e-5 d.
//
// The Views hold each field in the type its mode keeps it in (PrecisionTraits below; the grains'
// fields in kernels/Particles.hpp, u_t in kernels/NeighborList.hpp): a float field takes half the
// memory and half the traffic. Radius, mass, the bookkeeping fields, messages, checkpoints and
// output stay double (a float converts to double and back exactly).
#include <type_traits>

namespace bagnold {

enum class Precision { Double, Mixed, Float };

// Whether this build dispatches the mixed and float modes (CMake's BAGNOLD_ALL_PRECISIONS; the
// tests' set-up turns it on). Off, the dispatch compiles double alone: a third of the force kernels.
#ifndef BAGNOLD_ALL_PRECISIONS  // set by CMake on bagnold_base for everything that links it
#define BAGNOLD_ALL_PRECISIONS 0
#endif
inline constexpr bool kAllPrecisions = BAGNOLD_ALL_PRECISIONS != 0;

inline constexpr const char* precision_name(Precision p) {
  return p == Precision::Double ? "double" : p == Precision::Mixed ? "mixed" : "float";
}

template <Precision P>
struct PrecisionTraits {
  using Real = std::conditional_t<P == Precision::Double, double, float>;     // velocities, spins, u_t
  using Position = std::conditional_t<P == Precision::Float, float, double>;  // positions
  using Sum = std::conditional_t<P == Precision::Float, float, double>;       // per-grain force sums
};

}  // namespace bagnold
