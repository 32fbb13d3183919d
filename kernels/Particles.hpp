#pragma once
// Particle storage: structure of arrays in Kokkos Views, owned particles first, ghosts after.
// Ghosts are periodic images and copies of other ranks' grains alike (kernels/Halo.hpp): one index range.
// The precision P sets the stored type of each moving field (kernels/Precision.hpp): positions in
// Position, velocities, spins and the wall's u_t in Real, force and torque sums in Sum. Radius,
// mass and the bookkeeping fields stay double in every mode.
#include <Kokkos_Core.hpp>
#include <cstdint>

#include "GlobalId.hpp"
#include "Precision.hpp"

namespace bagnold {

template <class MemorySpace, Precision P = Precision::Double>
struct Particles {
  using memory_space = MemorySpace;
  static constexpr Precision precision = P;
  using Traits = PrecisionTraits<P>;
  using PositionView = Kokkos::View<typename Traits::Position* [3], MemorySpace>;
  using RealView = Kokkos::View<typename Traits::Real* [3], MemorySpace>;
  using SumView = Kokkos::View<typename Traits::Sum* [3], MemorySpace>;
  using Vec3View = Kokkos::View<double* [3], MemorySpace>;
  using ScalarView = Kokkos::View<double*, MemorySpace>;

  // Labelled though empty at first: Kokkos::resize keeps the label (summary.txt's memory_at_peak).
  PositionView x{"Particles::x", 0};
  RealView v{"Particles::v", 0}, omega{"Particles::omega", 0};
  SumView force{"Particles::force", 0}, torque{"Particles::torque", 0};
  PositionView x_at_build{"Particles::x_at_build", 0};  // owned positions at the last neighbor build (skin check)
  // an owned grain's row in the contact-history snapshot of a rebuild (kernels/ContactHistory.hpp)
  Kokkos::View<int*, MemorySpace> history_row{"Particles::history_row", 0};
  ScalarView radius{"Particles::radius", 0}, mass{"Particles::mass", 0};
  Kokkos::View<int*, MemorySpace> type{"Particles::type", 0};
  Kokkos::View<GlobalId*, MemorySpace> gid{"Particles::gid", 0};  // global id: the key of contact history
  Kokkos::View<std::uint8_t*, MemorySpace> frozen{"Particles::frozen", 0};
  Kokkos::View<int* [3], MemorySpace> image { "Particles::image", 0 };  // periodic image counters of owned particles
  RealView wall_shear{"Particles::wall_shear", 0};  // u_t of an owned grain's contact with a flat wall
  bool flat_wall = false;                           // wall_shear is kept (scenes with a flat wall only)
  // The mean-square displacement's reference of an owned grain (unwrapped y, z, 1 if it counts as
  // bulk), carried with the grain from rank to rank; kept once sampling has set it.
  Vec3View msd_reference{"Particles::msd_reference", 0};
  bool tracks_msd = false;
  // Gear predictor-corrector only (empty under velocity-Verlet): the higher time derivatives of
  // owned grains: acceleration and its rate for translation, angular acceleration and its rate.
  RealView acceleration{"Particles::acceleration", 0}, jerk{"Particles::jerk", 0};
  RealView spin_acceleration{"Particles::spin_acceleration", 0}, spin_jerk{"Particles::spin_jerk", 0};

  int n_owned = 0;
  int n_ghost = 0;

  int n_local() const { return n_owned + n_ghost; }
  int capacity() const { return static_cast<int>(x.extent(0)); }

  // Grow to hold at least n particles (owned + ghost), keeping the contents.
  void reserve(int n) {
    if (n <= capacity()) return;
    const int cap = n + n / 32 + 16;  // room for the ghost count to vary between rebuilds
    Kokkos::resize(x, cap);
    Kokkos::resize(v, cap);
    Kokkos::resize(omega, cap);
    Kokkos::resize(force, cap);
    Kokkos::resize(torque, cap);
    Kokkos::resize(radius, cap);
    Kokkos::resize(mass, cap);
    Kokkos::resize(type, cap);
    Kokkos::resize(gid, cap);
    Kokkos::resize(frozen, cap);
  }

  void reserve_owned_only(int n) {
    if (static_cast<int>(x_at_build.extent(0)) < n) Kokkos::resize(x_at_build, n);
    if (static_cast<int>(history_row.extent(0)) < n) Kokkos::resize(history_row, n);
    if (static_cast<int>(image.extent(0)) < n) Kokkos::resize(image, n);
    if (flat_wall && static_cast<int>(wall_shear.extent(0)) < n) Kokkos::resize(wall_shear, n);
    if (tracks_msd && static_cast<int>(msd_reference.extent(0)) < n) Kokkos::resize(msd_reference, n);
  }
  // Every array an owned grain carries when it changes rank or is written to a checkpoint (ghosts
  // need fewer: kernels/Halo.hpp). x_at_build is left out: a rebuild follows every move.
  template <class F>
  void for_each_owned_field(F&& f) {
    f("x", x);
    f("v", v);
    f("omega", omega);
    f("force", force);
    f("torque", torque);
    f("radius", radius);
    f("mass", mass);
    f("type", type);
    f("gid", gid);
    f("frozen", frozen);
    f("image", image);
    if (flat_wall) f("wall_shear", wall_shear);
    if (tracks_msd) f("msd_reference", msd_reference);
    if (has_gear_derivatives()) {
      f("acceleration", acceleration);
      f("jerk", jerk);
      f("spin_acceleration", spin_acceleration);
      f("spin_jerk", spin_jerk);
    }
  }
  // What a reorder of the owned range permutes: the owned fields, and during a rebuild each
  // grain's history row (a grain that changes rank gets a new one there, so it is not sent).
  template <class F>
  void for_each_reordered_field(F&& f) {
    for_each_owned_field(f);
    f("history_row", history_row);
  }
  bool has_gear_derivatives() const { return acceleration.extent(0) > 0; }
  void reserve_gear_derivatives(int n) {
    for (RealView* d : {&acceleration, &jerk, &spin_acceleration, &spin_jerk})
      if (static_cast<int>(d->extent(0)) < n) Kokkos::resize(*d, n);
  }
};

}  // namespace bagnold
