#pragma once
// Ghost particles, for periodic images and for the neighbor ranks alike. The plan is a list of
// swaps, LAMMPS's scheme: for x, then y, then z, each rank sends the particles (owned, and the
// ghosts earlier swaps gave it) within the cutoff of its low face to the rank below and those
// near its high face to the rank above, shifted by a box length where the send crosses the
// periodic boundary. Corners come from ghosts passed on. With one rank in a direction the
// partner is this rank and the swap is a local copy; that is the whole single-rank periodic
// scheme. These are the device kernels of a swap; src/engine/HaloExchange.hpp moves the bytes.
#include <type_traits>

#include "Box.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

// Map owned particles back into the periodic box, counting image crossings (at rebuilds).
template <class ExecSpace, class MemorySpace, Precision P>
void wrap_into_box(const ExecSpace& space, const Particles<MemorySpace, P>& p, const Box& box) {
  const auto x = p.x;
  const auto image = p.image;
  const Box b = box;
  Kokkos::parallel_for(
      "Halo::wrap_into_box", Kokkos::RangePolicy<ExecSpace>(space, 0, p.n_owned), KOKKOS_LAMBDA(const int i) {
        for (int d = 0; d < 3; ++d) {
          if (!b.periodic[d]) continue;
          const double length = b.hi[d] - b.lo[d];
          while (x(i, d) >= b.hi[d]) {
            x(i, d) -= length;
            image(i, d) += 1;
          }
          while (x(i, d) < b.lo[d]) {
            x(i, d) += length;
            image(i, d) -= 1;
          }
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
template <class ExecSpace, class MemorySpace, Precision P>
int select_for_swap(const ExecSpace& space, const Particles<MemorySpace, P>& p, int n_candidates, int d, int side,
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
template <class ExecSpace, class MemorySpace, Precision P>
void copy_swap(const ExecSpace& space, const Particles<MemorySpace, P>& p, const Kokkos::View<int*, MemorySpace>& index,
               int from, int n, int to, Vec3 shift, bool with_static) {
  const auto x = p.x;  // (one declaration each: x and v may be stored in different types)
  const auto v = p.v, omega = p.omega;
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

// A ghost's values in a message, one list for packing and unpacking: slot k of a particle's
// kGhostMoving (+ kGhostStatic) doubles holds field(k) below. The Views are copied by value,
// as a device kernel needs.
template <class MemorySpace, Precision P>
struct GhostMessage {
  typename Particles<MemorySpace, P>::PositionView x;
  typename Particles<MemorySpace, P>::RealView v, omega;
  Kokkos::View<double*, MemorySpace> radius, mass;
  Kokkos::View<int*, MemorySpace> type;
  Kokkos::View<GlobalId*, MemorySpace> gid;  // exact as a double below 2^53
  Kokkos::View<std::uint8_t*, MemorySpace> frozen;
  bool with_static;
  GhostMessage(const Particles<MemorySpace, P>& p, bool with_static_)
      : x(p.x),
        v(p.v),
        omega(p.omega),
        radius(p.radius),
        mass(p.mass),
        type(p.type),
        gid(p.gid),
        frozen(p.frozen),
        with_static(with_static_) {}
  KOKKOS_INLINE_FUNCTION int stride() const { return kGhostMoving + (with_static ? kGhostStatic : 0); }

  // op(slot, field of particle i): x, v, omega, then radius, mass, type, gid, frozen
  template <class Op>
  KOKKOS_INLINE_FUNCTION void fields(int i, Op&& op) const {
    for (int d = 0; d < 3; ++d) {
      op(d, x(i, d));
      op(3 + d, v(i, d));
      op(6 + d, omega(i, d));
    }
    if (!with_static) return;
    op(9, radius(i));
    op(10, mass(i));
    op(11, type(i));
    op(12, gid(i));
    op(13, frozen(i));
  }
};

// Particles index[from, from + n) into a message, shifted by `shift` box lengths.
template <class ExecSpace, class MemorySpace, Precision P>
void pack_swap(const ExecSpace& space, const Particles<MemorySpace, P>& p, const Kokkos::View<int*, MemorySpace>& index,
               int from, int n, Vec3 shift, bool with_static, const Kokkos::View<double*, MemorySpace>& buffer) {
  const GhostMessage<MemorySpace, P> message(p, with_static);
  Kokkos::parallel_for(
      "Halo::pack", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const int i = index(from + k);
        double* b = &buffer(static_cast<size_t>(k) * message.stride());
        message.fields(i, [&](int slot, auto value) { b[slot] = static_cast<double>(value); });
        b[0] += shift.x;  // (one rounding, as x + shift)
        b[1] += shift.y;
        b[2] += shift.z;
      });
}

// Ghosts [to, to + n) from a message.
template <class ExecSpace, class MemorySpace, Precision P>
void unpack_swap(const ExecSpace& space, const Particles<MemorySpace, P>& p, int to, int n, bool with_static,
                 const Kokkos::View<double*, MemorySpace>& buffer) {
  const GhostMessage<MemorySpace, P> message(p, with_static);
  Kokkos::parallel_for(
      "Halo::unpack", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        const double* b = &buffer(static_cast<size_t>(k) * message.stride());
        message.fields(to + k, [&](int slot, auto& field) {
          field = static_cast<std::remove_reference_t<decltype(field)>>(b[slot]);
        });
      });
}

// ---- whole per-particle records, for migration and checkpoints

// Doubles one entry of `view` takes in a record.
template <class View>
constexpr int field_width() {
  if constexpr (View::rank == 1)
    return 1;
  else
    return static_cast<int>(View::static_extent(1));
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
        for (int c = 0; c < width; ++c)
          record(static_cast<size_t>(k) * stride + offset + c) = static_cast<double>(detail::entry(view, i, c));
      });
}

// view(first + k, c) = record(k * stride + offset + c)
template <class ExecSpace, class View, class MemorySpace>
void unpack_field(const ExecSpace& space, const View& view, int first, int n,
                  const Kokkos::View<double*, MemorySpace>& record, int stride, int offset) {
  using T = typename View::non_const_value_type;
  constexpr int width = field_width<View>();
  Kokkos::parallel_for(
      "Halo::unpack_field", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(const int k) {
        for (int c = 0; c < width; ++c)
          detail::entry(view, first + k, c) = static_cast<T>(record(static_cast<size_t>(k) * stride + offset + c));
      });
}

// Total record width of the owned fields (Particles::for_each_owned_field).
template <class MemorySpace, Precision P>
int owned_record_width(Particles<MemorySpace, P>& p) {
  int width = 0;
  p.for_each_owned_field(
      [&](const char*, auto& view) { width += field_width<std::remove_reference_t<decltype(view)>>(); });
  return width;
}

template <class ExecSpace, class MemorySpace, Precision P>
void pack_owned(const ExecSpace& space, Particles<MemorySpace, P>& p, const Kokkos::View<int*, MemorySpace>& index,
                int n, const Kokkos::View<double*, MemorySpace>& record, int stride) {
  int offset = 0;
  p.for_each_owned_field([&](const char*, auto& view) {
    pack_field(space, view, index, n, record, stride, offset);
    offset += field_width<std::remove_reference_t<decltype(view)>>();
  });
}

template <class ExecSpace, class MemorySpace, Precision P>
void unpack_owned(const ExecSpace& space, Particles<MemorySpace, P>& p, int first, int n,
                  const Kokkos::View<double*, MemorySpace>& record, int stride) {
  int offset = 0;
  p.for_each_owned_field([&](const char*, auto& view) {
    unpack_field(space, view, first, n, record, stride, offset);
    offset += field_width<std::remove_reference_t<decltype(view)>>();
  });
}

}  // namespace bagnold
