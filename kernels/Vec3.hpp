#pragma once
// Small device-callable 3-vector. Particle data stays in SoA Views; a Vec3 lives in registers.
// Vec3T<float> carries the single-precision arithmetic of the float and mixed modes
// (kernels/Precision.hpp); Vec3 is the double one used everywhere else.
#include <Kokkos_Core.hpp>

namespace bagnold {

template <class T>
struct Vec3T {
  T x, y, z;
};
using Vec3 = Vec3T<double>;

namespace detail {
template <class T>
struct same {
  using type = T;
};  // a scalar argument that takes the vector's type, not its own
}  // namespace detail
template <class T>
using Scalar = typename detail::same<T>::type;

template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> operator+(Vec3T<T> a, Vec3T<T> b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> operator-(Vec3T<T> a, Vec3T<T> b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> operator-(Vec3T<T> a) {
  return {-a.x, -a.y, -a.z};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> operator*(Scalar<T> s, Vec3T<T> a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> operator*(Vec3T<T> a, Scalar<T> s) {
  return {a.x * s, a.y * s, a.z * s};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T>& operator+=(Vec3T<T>& a, Vec3T<T> b) {
  a.x += b.x;
  a.y += b.y;
  a.z += b.z;
  return a;
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T>& operator-=(Vec3T<T>& a, Vec3T<T> b) {
  a.x -= b.x;
  a.y -= b.y;
  a.z -= b.z;
  return a;
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T dot(Vec3T<T> a, Vec3T<T> b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T norm2(Vec3T<T> a) {
  return dot(a, a);
}
KOKKOS_FORCEINLINE_FUNCTION double square_root(double a) { return Kokkos::Experimental::sqrt(a); }
KOKKOS_FORCEINLINE_FUNCTION float square_root(float a) { return Kokkos::Experimental::sqrt(a); }
template <class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> cross(Vec3T<T> a, Vec3T<T> b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
// Convert a vector to another precision (a no-op for the same type).
template <class To, class From>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<To> convert(Vec3T<From> a) {
  return {To(a.x), To(a.y), To(a.z)};
}

template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 load(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}
template <class View, class T>
KOKKOS_FORCEINLINE_FUNCTION void store(const View& v, int i, Vec3T<T> a) {
  v(i, 0) = a.x;
  v(i, 1) = a.y;
  v(i, 2) = a.z;
}

}  // namespace bagnold
