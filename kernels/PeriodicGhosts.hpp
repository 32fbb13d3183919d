#pragma once
// Periodic images as ghost particles. A ghost plan lists, for each ghost, the owned particle it
// copies and the image shift; the MPI halo of a later issue adds ghosts from other ranks to the
// same index range. Built at neighbor rebuilds, applied (positions, velocities, spins) every step.
#include "Box.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

template <class MemorySpace>
struct GhostPlan {
  Kokkos::View<int*, MemorySpace> source;      // owned index each ghost copies
  Kokkos::View<int* [3], MemorySpace> shift;   // image shift in box lengths
  Kokkos::View<int*, MemorySpace> first;       // per owned particle: first ghost slot (scan)
  int n_ghost = 0;
};

// Map owned particles back into the periodic box, counting image crossings.
template <class ExecSpace, class MemorySpace>
void wrap_into_box(const ExecSpace& space, const Particles<MemorySpace>& p, const Box& box) {
  const auto x = p.x;
  const auto image = p.image;
  const Box b = box;
  Kokkos::parallel_for(
      "PeriodicGhosts::wrap_into_box", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) {
          if (!b.periodic[d]) continue;
          const double length = b.hi[d] - b.lo[d];
          while (x(i, d) >= b.hi[d]) { x(i, d) -= length; image(i, d) += 1; }
          while (x(i, d) < b.lo[d]) { x(i, d) += length; image(i, d) -= 1; }
        }
      });
}

namespace detail {
// Image shifts a particle needs in one direction: 0 always, +1 when it sits within `cut` of the
// low face (its image appears beyond the high face), -1 near the high face.
KOKKOS_INLINE_FUNCTION int image_options(const Box& b, int d, double xd, double cut, int* out) {
  out[0] = 0;
  if (!b.periodic[d]) return 1;
  int n = 1;
  if (xd < b.lo[d] + cut) out[n++] = +1;
  if (xd >= b.hi[d] - cut) out[n++] = -1;
  return n;
}
}  // namespace detail

// Build the ghost plan for every image within `cut` of the box, then fill the ghosts.
template <class ExecSpace, class MemorySpace>
void build_periodic_ghosts(const ExecSpace& space, Particles<MemorySpace>& p, const Box& box,
                           double cut, GhostPlan<MemorySpace>& plan) {
  const int n_owned = p.n_owned;
  if (static_cast<int>(plan.first.extent(0)) < n_owned + 1) Kokkos::resize(plan.first, n_owned + 1);
  const auto first = plan.first;
  const auto x = p.x;
  const Box b = box;
  int n_ghost = 0;
  Kokkos::parallel_scan(
      "PeriodicGhosts::count", Kokkos::RangePolicy<ExecSpace>(space, 0, n_owned + 1),
      KOKKOS_LAMBDA(const int i, int& offset, const bool final) {
        if (final) first(i) = offset;
        if (i == n_owned) return;
        int opt[3][3];
        const int n = detail::image_options(b, 0, x(i, 0), cut, opt[0]) *
                      detail::image_options(b, 1, x(i, 1), cut, opt[1]) *
                      detail::image_options(b, 2, x(i, 2), cut, opt[2]);
        offset += n - 1;
      },
      n_ghost);
  plan.n_ghost = n_ghost;
  if (static_cast<int>(plan.source.extent(0)) < n_ghost) {
    Kokkos::resize(plan.source, n_ghost + n_ghost / 8 + 16);
    Kokkos::resize(plan.shift, n_ghost + n_ghost / 8 + 16);
  }
  p.reserve(n_owned + n_ghost);
  p.n_ghost = n_ghost;
  const auto source = plan.source;
  const auto shift = plan.shift;
  Kokkos::parallel_for(
      "PeriodicGhosts::plan", Kokkos::RangePolicy<ExecSpace>(space, 0, n_owned),
      KOKKOS_LAMBDA(const int i) {
        int opt[3][3];
        int n[3];
        for (int d = 0; d < 3; ++d) n[d] = detail::image_options(b, d, x(i, d), cut, opt[d]);
        int g = first(i);
        for (int a = 0; a < n[0]; ++a)
          for (int c = 0; c < n[1]; ++c)
            for (int e = 0; e < n[2]; ++e) {
              if (a == 0 && c == 0 && e == 0) continue;
              source(g) = i;
              shift(g, 0) = opt[0][a];
              shift(g, 1) = opt[1][c];
              shift(g, 2) = opt[2][e];
              ++g;
            }
      });
  // Static per-particle data of the ghosts; the moving part follows in update_periodic_ghosts.
  const auto radius = p.radius;
  const auto mass = p.mass;
  const auto type = p.type;
  const auto gid = p.gid;
  const auto frozen = p.frozen;
  Kokkos::parallel_for(
      "PeriodicGhosts::copy_static", Kokkos::RangePolicy<ExecSpace>(space, 0, n_ghost),
      KOKKOS_LAMBDA(const int g) {
        const int i = source(g);
        const int k = n_owned + g;
        radius(k) = radius(i);
        mass(k) = mass(i);
        type(k) = type(i);
        gid(k) = gid(i);
        frozen(k) = frozen(i);
      });
}

// Forward update of ghost positions, velocities and spins from their owners.
template <class ExecSpace, class MemorySpace>
void update_periodic_ghosts(const ExecSpace& space, const Particles<MemorySpace>& p, const Box& box,
                            const GhostPlan<MemorySpace>& plan) {
  const int n_owned = p.n_owned;
  const auto x = p.x;
  const auto v = p.v;
  const auto omega = p.omega;
  const auto source = plan.source;
  const auto shift = plan.shift;
  const double lx = box.length(0), ly = box.length(1), lz = box.length(2);
  Kokkos::parallel_for(
      "PeriodicGhosts::update", Kokkos::RangePolicy<ExecSpace>(space, 0, plan.n_ghost),
      KOKKOS_LAMBDA(const int g) {
        const int i = source(g);
        const int k = n_owned + g;
        x(k, 0) = x(i, 0) + shift(g, 0) * lx;
        x(k, 1) = x(i, 1) + shift(g, 1) * ly;
        x(k, 2) = x(i, 2) + shift(g, 2) * lz;
        for (int d = 0; d < 3; ++d) {
          v(k, d) = v(i, d);
          omega(k, d) = omega(i, d);
        }
      });
}

}  // namespace bagnold
