#pragma once
// Shared test harness: every typed test runs once per enabled backend (named Serial, OpenMP,
// Cuda); ctest runs the OpenMP instances with 1 and with 2 threads.
#include <gtest/gtest.h>

#include <Kokkos_Core.hpp>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "scene/InitialState.hpp"
#include "scene/Scene.hpp"
#include "engine/Simulation.hpp"

namespace bagnold::test {

using Backends = ::testing::Types<
#ifdef KOKKOS_ENABLE_SERIAL
    Kokkos::Serial
#endif
#ifdef KOKKOS_ENABLE_OPENMP
    ,
    Kokkos::OpenMP
#endif
#ifdef KOKKOS_ENABLE_CUDA
    ,
    Kokkos::Cuda
#endif
    >;

// Serial and OpenMP; a device backend (Cuda) has memory the host cannot read.
template <class ExecSpace>
constexpr bool host_backend =
    Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;

struct BackendName {
  template <class T>
  static std::string GetName(int) {
    return T::name();
  }
};

// A scene with no gravity and Model L defaults; tests change what they need.
inline Scene plain_scene(double kn = 2e5, double gamma_n = 0.0, double mu = 0.0) {
  Scene s;
  s.path = "<test>";
  s.name = "test";
  s.contact.kn = kn;
  s.contact.gamma_n = gamma_n;
  s.contact.mu = mu;
  s.gravity = 0.0;
  s.theta_degrees = 0.0;
  s.run.dt = 1e-4;
  s.run.skin = 0.1;
  s.particles.frozen_types = {};
  return s;
}

inline HostParticles empty_box(double lx, double ly, double lz, bool periodic_z = false) {
  HostParticles p;
  p.box.lo[0] = p.box.lo[1] = p.box.lo[2] = 0.0;
  p.box.hi[0] = lx;
  p.box.hi[1] = ly;
  p.box.hi[2] = lz;
  p.box.periodic[0] = p.box.periodic[1] = true;
  p.box.periodic[2] = periodic_z;
  return p;
}

// |a - b|^2 with each periodic direction of the box taken by the minimum-image rule.
inline double minimum_image_distance2(const Box& box, const std::array<double, 3>& a, const std::array<double, 3>& b) {
  double r2 = 0;
  for (int d = 0; d < 3; ++d) {
    double del = a[d] - b[d];
    if (box.periodic[d]) del -= box.length(d) * std::round(del / box.length(d));
    r2 += del * del;
  }
  return r2;
}

// Unit-density sphere of diameter d: m = pi d^3 / 6, like LAMMPS.
inline void add_sphere(HostParticles& p, GlobalId id, std::array<double, 3> x, std::array<double, 3> v = {0, 0, 0},
                       double d = 1.0, int type = 1) {
  const double r = 0.5 * d;
  p.add(id, type, r, 4.0 * M_PI / 3.0 * r * r * r, x);
  p.v.back() = v;
}

template <class View>
using HostCopy = decltype(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), std::declval<View>()));

// Host copies of a simulation's list, history and the per-particle data tests look at.
template <class ExecSpace, Precision P = Precision::Double>
struct HostList {
  using M = typename ExecSpace::memory_space;
  explicit HostList(Simulation<ExecSpace, P>& sim)
      : n_owned(sim.state().particles.n_owned),
        gid(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.gid)),
        x(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.x)),
        radius(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().particles.radius)),
        offsets(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().list.offsets)),
        partners(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().list.partners)),
        shear(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sim.state().list.shear)) {}
  double distance2(int i, int j) const {
    double r2 = 0;
    for (int d = 0; d < 3; ++d) r2 += (x(i, d) - x(j, d)) * (x(i, d) - x(j, d));
    return r2;
  }
  int n_owned;
  HostCopy<Kokkos::View<GlobalId*, M>> gid;
  HostCopy<typename Particles<M, P>::PositionView> x;
  HostCopy<Kokkos::View<double*, M>> radius;
  HostCopy<Kokkos::View<int*, M>> offsets, partners;
  HostCopy<typename NeighborList<M, P>::ShearView> shear;
};

// u_t stored in the row of particle a for partner b (zero vector when no slot exists).
template <class ExecSpace, Precision P>
std::array<double, 3> contact_history(Simulation<ExecSpace, P>& sim, GlobalId a, GlobalId b) {
  const HostList<ExecSpace, P> h(sim);
  for (int i = 0; i < h.n_owned; ++i) {
    if (h.gid(i) != a) continue;
    for (int k = h.offsets(i); k < h.offsets(i + 1); ++k)
      if (h.gid(h.partners(k)) == b) return {h.shear(k, 0), h.shear(k, 1), h.shear(k, 2)};
  }
  return {0, 0, 0};
}

}  // namespace bagnold::test
