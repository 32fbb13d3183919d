#pragma once
// Particle storage: structure of arrays in Kokkos Views, owned particles first, ghosts after.
// Ghosts are periodic images and copies of other ranks' grains alike (kernels/Halo.hpp): one index range.
#include <Kokkos_Core.hpp>
#include <cstdint>

#include "GlobalId.hpp"

namespace bagnold {

template <class MemorySpace>
struct Particles {
  using memory_space = MemorySpace;
  using Vec3View = Kokkos::View<double* [3], MemorySpace>;
  using ScalarView = Kokkos::View<double*, MemorySpace>;

  Vec3View x, v, omega, force, torque;
  Vec3View x_at_build;                       // owned positions at the last neighbor build (skin check)
  ScalarView radius, mass;
  Kokkos::View<int*, MemorySpace> type;
  Kokkos::View<GlobalId*, MemorySpace> gid;  // global id: the key of contact history
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  Kokkos::View<int* [3], MemorySpace> image;  // periodic image counters of owned particles
  Vec3View wall_shear;                        // u_t of an owned grain's contact with a flat wall
  // Gear predictor-corrector only (empty under velocity-Verlet): the higher time derivatives of
  // owned grains: acceleration and its rate for translation, angular acceleration and its rate.
  Vec3View acceleration, jerk, spin_acceleration, spin_jerk;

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
    if (static_cast<int>(image.extent(0)) < n) Kokkos::resize(image, n);
    if (static_cast<int>(wall_shear.extent(0)) < n) Kokkos::resize(wall_shear, n);
  }
  // Every array an owned grain carries when it changes rank or is written to a checkpoint (ghosts
  // need fewer: kernels/Halo.hpp). x_at_build is left out: a rebuild follows every move.
  template <class F>
  void for_each_owned_field(F&& f) {
    f("x", x); f("v", v); f("omega", omega); f("force", force); f("torque", torque); f("radius", radius);
    f("mass", mass); f("type", type); f("gid", gid); f("frozen", frozen); f("image", image); f("wall_shear", wall_shear);
    if (has_gear_derivatives()) {
      f("acceleration", acceleration); f("jerk", jerk); f("spin_acceleration", spin_acceleration); f("spin_jerk", spin_jerk);
    }
  }
  bool has_gear_derivatives() const { return acceleration.extent(0) > 0; }
  void reserve_gear_derivatives(int n) {
    for (Vec3View* d : {&acceleration, &jerk, &spin_acceleration, &spin_jerk})
      if (static_cast<int>(d->extent(0)) < n) Kokkos::resize(*d, n);
  }
};

}  // namespace bagnold
