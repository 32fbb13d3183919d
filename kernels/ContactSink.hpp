#pragma once
// What a contact loop hands on besides forces, on the steps that ask for it: each contact's stress
// share (profile sampling steps of a scene with stress) and its energy bookkeeping (every step of
// a scene with the energy budget). One sink type serves both, switched at run time, so a scene
// with either compiles one more variant of the force kernels, not two; NoSink costs nothing.
#include <Kokkos_Core.hpp>

#include "EnergyBudget.hpp"
#include "Profiles.hpp"
#include "Vec3.hpp"

namespace bagnold {

struct NoSink {
  static constexpr bool active = false;
  KOKKOS_INLINE_FUNCTION void contact(Vec3, Vec3, Vec3, double) const {}
};

template <class MemorySpace>
using BudgetTerms = Kokkos::View<double * [budget::Count], MemorySpace>;  // (grain, term)

template <class MemorySpace>
struct ContactSink {
  static constexpr bool active = true;
  bool stress = false;  // this step adds the contact stress to the profile bins
  bool budget = false;  // this step books each contact's energy terms on its grains
  ProfileGrid grid;
  ProfileSums<MemorySpace> sums;
  BudgetTerms<MemorySpace> work;

  // Adds weight * (x_i - x_j) (x) F_ij to the bins the branch from x_j to x_i crosses.
  KOKKOS_INLINE_FUNCTION void contact(Vec3 xi, Vec3 del, Vec3 f, double weight) const {
    if (!stress) return;
    const double zi = xi.z, zj = xi.z - del.z;
    int first, last;
    grid.span(zi < zj ? zi : zj, zi < zj ? zj : zi, first, last);
    const double r[3] = {del.x, del.y, del.z};
    const double F[3] = {f.x, f.y, f.z};
    for (int b = first; b <= last; ++b) {
      const double w = weight * grid.segment_weight(b, zj, zi);
      if (w == 0.0) continue;
      for (int a = 0; a < 3; ++a)
        for (int c = 0; c < 3; ++c) Kokkos::atomic_add(&sums(b, field::ContactStress + 3 * a + c), w * r[a] * F[c]);
    }
  }

  // A contact's terms: half to each grain where this row holds the pair for both (a half list's
  // owned pair), else this row's share to i alone. (The rows that may add to j are the ones that
  // add j's reaction force: the loop's schedule keeps them apart.)
  template <class R>
  KOKKOS_INLINE_FUNCTION void book(int i, int j, bool both, double share, const ContactWork<R>& w) const {
    const double to_i = both ? 0.5 : share;
    for (int t = 0; t < budget::kContactTerms; ++t) work(i, t) += to_i * double(w.term[t]);
    if (both)
      for (int t = 0; t < budget::kContactTerms; ++t) work(j, t) += 0.5 * double(w.term[t]);
  }
};

// The step's budget over this rank's owned grains: the terms their contacts booked (the next
// step's force phase clears them), and gravity's work m g . v dt with v the drift's velocity (the force
// phase runs between the drift and the closing half-kick), so that it equals the loss of
// potential energy exactly. Adds to total[0, budget::Count).
template <class ExecSpace, class MemorySpace, Precision P>
struct BudgetStepSums {
  using value_type = double[];
  using size_type = int;
  const int value_count = budget::Count;
  BudgetTerms<MemorySpace> work;
  typename Particles<MemorySpace, P>::RealView v;
  Kokkos::View<double*, MemorySpace> mass;
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  Vec3 g_dt;

  KOKKOS_INLINE_FUNCTION void operator()(const int i, value_type sum) const {
    for (int t = 0; t < budget::kContactTerms; ++t) sum[t] += work(i, t);
    if (!frozen(i)) sum[budget::Gravity] += mass(i) * dot(g_dt, load(v, i));
  }
  KOKKOS_INLINE_FUNCTION void init(value_type sum) const {
    for (int t = 0; t < budget::Count; ++t) sum[t] = 0.0;
  }
  KOKKOS_INLINE_FUNCTION void join(volatile value_type a, const volatile value_type b) const {
    for (int t = 0; t < budget::Count; ++t) a[t] += b[t];
  }
};

template <class ExecSpace, class MemorySpace, Precision P>
void budget_step_sums(const ExecSpace& space, const Particles<MemorySpace, P>& p, const BudgetTerms<MemorySpace>& work,
                      Vec3 gravity, double dt, double* total) {
  BudgetStepSums<ExecSpace, MemorySpace, P> f{budget::Count, work, p.v, p.mass, p.frozen, dt * gravity};
  double step[budget::Count];
  Kokkos::parallel_reduce("Budget::step_sums", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), f, step);
  for (int t = 0; t < budget::Count; ++t) total[t] += step[t];
}

// Depth profiles of the last step's dissipation rates, by grain centre, into
// sums(bin, 0..2): the dashpots (normal and tangential), sliding friction, opened contacts.
template <class MemorySpace>
using DissipationSums = Kokkos::View<double* [3], Kokkos::LayoutRight, MemorySpace>;

template <class ExecSpace, class MemorySpace, Precision P>
void sample_dissipation(const ExecSpace& space, const Particles<MemorySpace, P>& p,
                        const BudgetTerms<MemorySpace>& work, double dt, const ProfileGrid& grid,
                        const DissipationSums<MemorySpace>& sums) {
  const auto x = p.x;
  const auto frozen = p.frozen;
  const ProfileGrid g = grid;
  const double per_time = 1.0 / dt;
  Kokkos::parallel_for(
      "Profiles::dissipation", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), KOKKOS_LAMBDA(const int i) {
        if (frozen(i)) return;
        const double zc = x(i, 2);
        const double rate[3] = {per_time * (work(i, budget::NormalDamping) + work(i, budget::TangentialDamping)),
                                per_time * work(i, budget::Friction), per_time * work(i, budget::Opened)};
        int first, last;
        g.span(zc, zc, first, last);
        for (int b = first; b <= last; ++b) {
          const double w = g.centre_weight(b, zc);
          if (w == 0.0) continue;
          for (int k = 0; k < 3; ++k) Kokkos::atomic_add(&sums(b, k), w * rate[k]);
        }
      });
}

}  // namespace bagnold
