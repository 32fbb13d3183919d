#pragma once
// Reductions for thermo output and the neighbor-skin check.
#include "NeighborList.hpp"
#include "Particles.hpp"
#include "SkinFrame.hpp"
#include "Vec3.hpp"

namespace bagnold {

struct KineticEnergies {
  double translational = 0;  // sum 1/2 m v^2
  double rotational = 0;     // sum 1/2 I w^2
};

template <class ExecSpace, class MemorySpace, Precision P>
KineticEnergies kinetic_energies(const ExecSpace& space, const Particles<MemorySpace, P>& p, double inertia_factor) {
  const auto v = p.v;
  const auto omega = p.omega;
  const auto mass = p.mass;
  const auto radius = p.radius;
  double mv2 = 0, iw2 = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::kinetic_energies", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& a, double& b) {
        a += mass(i) * norm2(load(v, i));
        b += mass(i) * radius(i) * radius(i) * norm2(load(omega, i));
      },
      mv2, iw2);
  return {0.5 * mv2, 0.5 * inertia_factor * iw2};
}

// Largest squared displacement of an owned moving particle since the last neighbor build, less
// the mean flow's shift (kernels/SkinFrame.hpp; zero: LAMMPS's check), as the drift measures it.
template <class ExecSpace, class MemorySpace, Precision P>
double max_displacement_squared(const ExecSpace& space, const Particles<MemorySpace, P>& p, const FlowShift shift) {
  const auto x = p.x;
  const auto x0 = p.x_at_build;
  const auto frozen = p.frozen;
  double result = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::max_displacement", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, double& m) {
        if (frozen(i)) return;  // (never moves; Simulation::needs_rebuild counts its shift)
        const double zb = x0(i, 2);
        // (in double, as the drift forms it, whatever the positions' storage)
        double d2 =
            squared_in_frame(double(x(i, 0)) - x0(i, 0), double(x(i, 1)) - x0(i, 1), double(x(i, 2)) - zb, zb, shift);
        if (!(d2 == d2)) d2 = 1e300;  // a NaN position must not hide from the skin check (Simulation::step stops on it)
        m = d2 > m ? d2 : m;
      },
      Kokkos::Max<double>(result));
  return result;
}

struct ContactCount {
  long pairs = 0;          // touching pairs, each once
  long per_grain_sum = 0;  // contacts summed over moving grains: a moving pair twice, one with a frozen grain once
  long twice = 0;          // 2 x pairs: what sums over ranks (a pair's two rows may sit on two ranks)
};

// A pair that two rows hold (kernels/NeighborList.hpp) counts once in each, one that a single row
// holds twice; a half list's pair of owned moving grains is a contact of both.
template <class ExecSpace, class MemorySpace, Precision P>
ContactCount count_contacts(const ExecSpace& space, const Particles<MemorySpace, P>& p,
                            const NeighborList<MemorySpace, P>& list) {
  const auto x = p.x;
  const auto radius = p.radius;
  const auto frozen = p.frozen;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  const bool half = list.half;
  const int n_owned = p.n_owned;
  long twice = 0, rows = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::count_contacts", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_rows),
      KOKKOS_LAMBDA(const int i, long& n, long& per_grain) {
        if (frozen(i)) return;
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = partners(s);
          const double radsum = radius(i) + radius(j);
          if (norm2(load(x, i) - load(x, j)) < radsum * radsum) {
            n += pair_listed_once(half, j, n_owned, frozen) ? 2 : 1;
            per_grain += half && j < n_owned && !frozen(j) ? 2 : 1;
          }
        }
      },
      twice, rows);
  return {twice / 2, rows, twice};
}

// Moving grains touching a flat wall at z = wall_z.
template <class ExecSpace, class MemorySpace, Precision P>
long wall_contacts(const ExecSpace& space, const Particles<MemorySpace, P>& p, double wall_z) {
  const auto x = p.x;
  const auto radius = p.radius;
  const auto frozen = p.frozen;
  long n = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::wall_contacts", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, long& c) { c += !frozen(i) && x(i, 2) - wall_z < radius(i); }, n);
  return n;
}

// The lowest owned index whose position, velocity, spin, force or torque is NaN or infinite;
// -1 when every value is finite.
template <class ExecSpace, class MemorySpace, Precision P>
int first_not_finite(const ExecSpace& space, const Particles<MemorySpace, P>& p) {
  const auto x = p.x;
  const auto v = p.v;
  const auto omega = p.omega;
  const auto force = p.force;
  const auto torque = p.torque;
  int first = p.n_owned;  // the reducer starts from its own identity (INT_MAX) whatever this holds
  Kokkos::parallel_reduce(
      "Diagnostics::first_not_finite", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, int& f) {
        for (int d = 0; d < 3; ++d) {
          const double s = x(i, d) + v(i, d) + omega(i, d) + force(i, d) + torque(i, d);
          if (!(s - s == 0.0) && i < f) f = i;  // NaN or infinity
        }
      },
      Kokkos::Min<int>(first));
  return first < p.n_owned ? first : -1;
}

// The deepest overlap of any listed contact, as a fraction of the smaller diameter.
template <class ExecSpace, class MemorySpace, Precision P>
double max_overlap_fraction(const ExecSpace& space, const Particles<MemorySpace, P>& p,
                            const NeighborList<MemorySpace, P>& list) {
  const auto x = p.x;
  const auto radius = p.radius;
  const auto offsets = list.offsets;
  const auto partners = list.partners;
  double worst = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::max_overlap", Kokkos::RangePolicy<ExecSpace>(space, 0, list.n_rows),
      KOKKOS_LAMBDA(const int i, double& m) {
        for (int s = offsets(i); s < offsets(i + 1); ++s) {
          const int j = partners(s);
          const double overlap = radius(i) + radius(j) - square_root(norm2(load(x, i) - load(x, j)));
          const double smaller = radius(i) < radius(j) ? radius(i) : radius(j);
          const double fraction = overlap / (2.0 * smaller);
          m = fraction > m ? fraction : m;
        }
      },
      Kokkos::Max<double>(worst));
  return worst;
}

// Number of moving (not frozen) owned grains and their mean height z (the pile's centre of
// mass for equal masses): the regime monitor's lift-off test.
struct MovingGrains {
  long count = 0;
  double mean_z = 0;
  double sum_z = 0;
};

template <class ExecSpace, class MemorySpace, Precision P>
MovingGrains moving_grains(const ExecSpace& space, const Particles<MemorySpace, P>& p) {
  const auto x = p.x;
  const auto frozen = p.frozen;
  long count = 0;
  double sum_z = 0;
  Kokkos::parallel_reduce(
      "Diagnostics::moving_grains", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i, long& n, double& z) {
        if (frozen(i)) return;
        n += 1;
        z += x(i, 2);
      },
      count, sum_z);
  return {count, count > 0 ? sum_z / count : 0.0, sum_z};
}

}  // namespace bagnold
