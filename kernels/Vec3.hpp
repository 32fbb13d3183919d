#pragma once
// Small device-callable 3-vector. Particle data stays in SoA Views; a Vec3 lives in registers.
#include <Kokkos_Core.hpp>

namespace bagnold {

struct Vec3 {
  double x, y, z;
};

KOKKOS_INLINE_FUNCTION Vec3 operator+(Vec3 a, Vec3 b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator-(Vec3 a, Vec3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator-(Vec3 a) { return {-a.x, -a.y, -a.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator*(double s, Vec3 a) { return {s * a.x, s * a.y, s * a.z}; }
KOKKOS_INLINE_FUNCTION Vec3 operator*(Vec3 a, double s) { return {a.x * s, a.y * s, a.z * s}; }
KOKKOS_INLINE_FUNCTION Vec3& operator+=(Vec3& a, Vec3 b) { a.x += b.x; a.y += b.y; a.z += b.z; return a; }
KOKKOS_INLINE_FUNCTION Vec3& operator-=(Vec3& a, Vec3 b) { a.x -= b.x; a.y -= b.y; a.z -= b.z; return a; }
KOKKOS_INLINE_FUNCTION double dot(Vec3 a, Vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
KOKKOS_INLINE_FUNCTION double norm2(Vec3 a) { return dot(a, a); }
KOKKOS_INLINE_FUNCTION double square_root(double a) { return Kokkos::Experimental::sqrt(a); }
KOKKOS_INLINE_FUNCTION Vec3 cross(Vec3 a, Vec3 b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

template <class View>
KOKKOS_INLINE_FUNCTION Vec3 load(const View& v, int i) { return {v(i, 0), v(i, 1), v(i, 2)}; }
template <class View>
KOKKOS_INLINE_FUNCTION void store(const View& v, int i, Vec3 a) { v(i, 0) = a.x; v(i, 1) = a.y; v(i, 2) = a.z; }

}  // namespace bagnold
