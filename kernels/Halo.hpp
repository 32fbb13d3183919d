#pragma once
// Ghost particles, for periodic images and for the neighbor ranks alike. The plan is a list of
// swaps, LAMMPS's scheme: for x, then y, then z, each rank sends the particles (owned, and the
// ghosts earlier swaps gave it) within the cutoff of its low face to the rank below and those
// near its high face to the rank above, shifted by a box length where the send crosses the
// periodic boundary. Corners come from ghosts passed on. With one rank in a direction the
// partner is this rank and the swap is a local copy; that is the whole single-rank periodic
// scheme. These are the device kernels of a swap; src/HaloExchange.hpp moves the bytes.
#include "Box.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// Map owned particles back into the periodic box, counting image crossings (at rebuilds).
template <class ExecSpace, class MemorySpace>
void wrap_into_box(const ExecSpace& space, const Particles<MemorySpace>& p, const Box& box) {
  const auto x = p.x;
  const auto image = p.image;
  const Box b = box;
  Kokkos::parallel_for(
      "Halo::wrap_into_box", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned),
      KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) {
          if (!b.periodic[d]) continue;
          const double length = b.hi[d] - b.lo[d];
          while (x(i, d) >= b.hi[d]) { x(i, d) -= length; image(i, d) += 1; }
          while (x(i, d) < b.lo[d]) { x(i, d) += length; image(i, d) -= 1; }
        }
      });
}

// The same on the host, bit for bit: which block a grain of the starting state belongs to.
inline double wrapped(const Box& b, int d, double xd) {
  if (!b.periodic[d]) return xd;
  const double length = b.hi[d] - b.lo[d];
  while (xd >= b.hi[d]) xd -= length;
  while (xd < b.lo[d]) xd += length;
  return xd;
}

// Values a ghost receives at every step, and once at each rebuild.
constexpr int kGhostMoving = 9;  // x, v, omega
constexpr int kGhostStatic = 5;  // radius, mass, type, gid, frozen

// Indices i < n_candidates with x(i, d) below `below` (side -1) or at or above `above` (side +1),
// written from index[at]; returns how many. Their order is by index: deterministic.
template <class ExecSpace, class MemorySpace>
int select_for_swap(const ExecSpace& space, const Particles<MemorySpace>& p, int n_candidates, int d, int side,
                    double threshold, Kokkos::View<int*, MemorySpace>& index, int at) {
  const auto x = p.x;
  int count = 0;
  Kokkos::parallel_reduce(
      "Halo::count_for_swap", Kokkos::RangePolicy<ExecSpace>(space, 0, n_candidates),
      KOKKOS_LAMBDA(const int i, int& n) { n += side < 0 ? x(i, d) < threshold : x(i, d) >= threshold; }, count);
  if (static_cast<int>(index.extent(0)) < at + count) Kokkos::resize(index, at + count + (at + count) / 4 + 16);
  const auto out = index;
  Kokkos::parallel_scan(
      "Halo::select_for_swap", Kokkos::RangePolicy<ExecSpace>(space, 0, n_candidates),
      KOKKOS_LAMBDA(const int i, int& k, const bool final) {
        const bool send = side < 0 ? x(i, d) < threshold : x(i, d) >= threshold;
        if (send && final) out(at + k) = i;
        k += send;
      });
  return count;
}

// Ghosts [to, to + n) copy index[from, from + n) on this rank, shifted by `shift` box lengths.
template <class ExecSpace, class MemorySpace>
void copy_swap(const ExecSpace& space, const Particles<MemorySpace>& p, const Kokkos::View<int*, MemorySpace>& index,
               int from, int n, int to, Vec3 shift, bool with_static) {
  const auto x = p.x, v = p.v, omega = p.omega;
  Kokkos::parallel_for(
      "Halo::copy_moving", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int i = index(from + k);
        const int g = to + k;
        x(g, 0) = x(i, 0) + shift.x;
        x(g, 1) = x(i, 1) + shift.y;
        x(g, 2) = x(i, 2) + shift.z;
        for (int d = 0; d < 3; ++d) {
          v(g, d) = v(i, d);
          omega(g, d) = omega(i, d);
        }
      });
  if (!with_static) return;
  const auto radius = p.radius, mass = p.mass;
  const auto type = p.type;
  const auto gid = p.gid;
  const auto frozen = p.frozen;
  Kokkos::parallel_for(
      "Halo::copy_static", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int i = index(from + k);
        const int g = to + k;
        radius(g) = radius(i);
        mass(g) = mass(i);
        type(g) = type(i);
        gid(g) = gid(i);
        frozen(g) = frozen(i);
      });
}

// The same values into a message: kGhostMoving (+ kGhostStatic) doubles per particle.
template <class ExecSpace, class MemorySpace>
void pack_swap(const ExecSpace& space, const Particles<MemorySpace>& p, const Kokkos::View<int*, MemorySpace>& index,
               int from, int n, Vec3 shift, bool with_static, const Kokkos::View<double*, MemorySpace>& buffer) {
  const auto x = p.x, v = p.v, omega = p.omega;
  const auto radius = p.radius, mass = p.mass;
  const auto type = p.type;
  const auto gid = p.gid;
  const auto frozen = p.frozen;
  const int stride = kGhostMoving + (with_static ? kGhostStatic : 0);
  Kokkos::parallel_for(
      "Halo::pack", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int i = index(from + k);
        double* b = &buffer(static_cast<size_t>(k) * stride);
        b[0] = x(i, 0) + shift.x;
        b[1] = x(i, 1) + shift.y;
        b[2] = x(i, 2) + shift.z;
        for (int d = 0; d < 3; ++d) {
          b[3 + d] = v(i, d);
          b[6 + d] = omega(i, d);
        }
        if (!with_static) return;
        b[9] = radius(i);
        b[10] = mass(i);
        b[11] = type(i);
        b[12] = static_cast<double>(gid(i));  // exact below 2^53
        b[13] = frozen(i);
      });
}

template <class ExecSpace, class MemorySpace>
void unpack_swap(const ExecSpace& space, const Particles<MemorySpace>& p, int to, int n, bool with_static,
                 const Kokkos::View<double*, MemorySpace>& buffer) {
  const auto x = p.x, v = p.v, omega = p.omega;
  const auto radius = p.radius, mass = p.mass;
  const auto type = p.type;
  const auto gid = p.gid;
  const auto frozen = p.frozen;
  const int stride = kGhostMoving + (with_static ? kGhostStatic : 0);
  Kokkos::parallel_for(
      "Halo::unpack", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int g = to + k;
        const double* b = &buffer(static_cast<size_t>(k) * stride);
        for (int d = 0; d < 3; ++d) {
          x(g, d) = b[d];
          v(g, d) = b[3 + d];
          omega(g, d) = b[6 + d];
        }
        if (!with_static) return;
        radius(g) = b[9];
        mass(g) = b[10];
        type(g) = static_cast<int>(b[11]);
        gid(g) = static_cast<GlobalId>(b[12]);
        frozen(g) = static_cast<std::uint8_t>(b[13]);
      });
}

// ---- whole per-particle records, for migration and checkpoints

// Doubles one entry of `view` takes in a record.
template <class View>
constexpr int field_width() {
  if constexpr (View::rank == 1) return 1;
  else return static_cast<int>(View::static_extent(1));
}

namespace detail {
// view(i) or view(i, c), decided outside the device lambdas (nvcc's extended lambdas do not
// take a first capture inside `if constexpr`).
template <class View>
KOKKOS_INLINE_FUNCTION typename View::reference_type entry(const View& view, int i, int c) {
  if constexpr (View::rank == 1) {
    (void)c;
    return view(i);
  } else {
    return view(i, c);
  }
}
}  // namespace detail

// record(k * stride + offset + c) = view(index(k), c)
template <class ExecSpace, class View, class MemorySpace>
void pack_field(const ExecSpace& space, const View& view, const Kokkos::View<int*, MemorySpace>& index, int n,
                const Kokkos::View<double*, MemorySpace>& record, int stride, int offset) {
  constexpr int width = field_width<View>();
  Kokkos::parallel_for(
      "Halo::pack_field", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int i = index(k);
        for (int c = 0; c < width; ++c) record(static_cast<size_t>(k) * stride + offset + c) = static_cast<double>(detail::entry(view, i, c));
      });
}

// view(first + k, c) = record(k * stride + offset + c)
template <class ExecSpace, class View, class MemorySpace>
void unpack_field(const ExecSpace& space, const View& view, int first, int n, const Kokkos::View<double*, MemorySpace>& record,
                  int stride, int offset) {
  using T = typename View::non_const_value_type;
  constexpr int width = field_width<View>();
  Kokkos::parallel_for(
      "Halo::unpack_field", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        for (int c = 0; c < width; ++c) detail::entry(view, first + k, c) = static_cast<T>(record(static_cast<size_t>(k) * stride + offset + c));
      });
}

// Total record width of the owned fields (Particles::for_each_owned_field).
template <class MemorySpace>
int owned_record_width(Particles<MemorySpace>& p) {
  int width = 0;
  p.for_each_owned_field([&](const char*, auto& view) { width += field_width<std::remove_reference_t<decltype(view)>>(); });
  return width;
}

template <class ExecSpace, class MemorySpace>
void pack_owned(const ExecSpace& space, Particles<MemorySpace>& p, const Kokkos::View<int*, MemorySpace>& index, int n,
                const Kokkos::View<double*, MemorySpace>& record, int stride) {
  int offset = 0;
  p.for_each_owned_field([&](const char*, auto& view) {
    pack_field(space, view, index, n, record, stride, offset);
    offset += field_width<std::remove_reference_t<decltype(view)>>();
  });
}

template <class ExecSpace, class MemorySpace>
void unpack_owned(const ExecSpace& space, Particles<MemorySpace>& p, int first, int n,
                  const Kokkos::View<double*, MemorySpace>& record, int stride) {
  int offset = 0;
  p.for_each_owned_field([&](const char*, auto& view) {
    unpack_field(space, view, first, n, record, stride, offset);
    offset += field_width<std::remove_reference_t<decltype(view)>>();
  });
}

}  // namespace bagnold
