#pragma once
// Lanes<T>: W values of T computed as one, so that the host's contact loop can run the contact law
// on W contacts at a time. The law is written once (ContactForces.hpp) for any arithmetic type: a
// scalar (the device, and hosts without GCC's vector extensions, W = 1) or a Pack<T, W>.
//
// Why: one contact is a long chain of dependent latency (two square roots, two divisions, dot
// products), and a core holds too few independent contacts in flight to hide it; W contacts in
// one chain share it (perf/README.md measured the gain). Each operation is IEEE-rounded lane by
// lane as the scalar one is; where the compiler fuses a multiply and an add may differ.
#include <cmath>

#include "Vec3.hpp"

#if defined(__GNUC__) && !defined(__CUDACC__) && !defined(KOKKOS_ENABLE_CUDA) && \
    (defined(__x86_64__) || defined(__aarch64__))
#define BAGNOLD_HOST_PACKS 1
#if defined(__x86_64__)
#include <immintrin.h>
#endif
#endif

namespace bagnold {

// scalar forms of the operations a Pack overloads, so the law reads the same for both
KOKKOS_FORCEINLINE_FUNCTION double choose(bool c, double a, double b) { return c ? a : b; }
KOKKOS_FORCEINLINE_FUNCTION float choose(bool c, float a, float b) { return c ? a : b; }
KOKKOS_FORCEINLINE_FUNCTION double absolute(double a) { return Kokkos::Experimental::fabs(a); }
KOKKOS_FORCEINLINE_FUNCTION float absolute(float a) { return Kokkos::Experimental::fabs(a); }
KOKKOS_FORCEINLINE_FUNCTION bool any(bool c) { return c; }
KOKKOS_FORCEINLINE_FUNCTION double lane(double a, int) { return a; }
KOKKOS_FORCEINLINE_FUNCTION float lane(float a, int) { return a; }
KOKKOS_FORCEINLINE_FUNCTION void set_lane(double& a, int, double value) { a = value; }
KOKKOS_FORCEINLINE_FUNCTION void set_lane(float& a, int, float value) { a = value; }

// a * b + c with one rounding where the target has fused multiply-add (every GPU, and hosts built
// for FMA), else with two: written out, so that a pass over packs and the per-grain one round
// alike whatever the compiler would have fused (kernels/VelocityVerlet.hpp)
#if defined(__CUDA_ARCH__) || defined(__FMA__) || defined(__aarch64__)
#define BAGNOLD_FUSED_MUL_ADD 1
#endif
KOKKOS_FORCEINLINE_FUNCTION double mul_add(double a, double b, double c) {
#if BAGNOLD_FUSED_MUL_ADD
  return ::fma(a, b, c);
#else
  return a * b + c;
#endif
}
KOKKOS_FORCEINLINE_FUNCTION float mul_add(float a, float b, float c) {
#if BAGNOLD_FUSED_MUL_ADD
  return ::fmaf(a, b, c);
#else
  return a * b + c;
#endif
}

#if BAGNOLD_HOST_PACKS
// lanes per pack: one vector register of the widest instruction set the build targets
template <class T>
constexpr int pack_width() {
#if defined(__AVX512F__)
  return 64 / sizeof(T);
#elif defined(__AVX__)
  return 32 / sizeof(T);
#else
  return 16 / sizeof(T);
#endif
}

template <class T, int W>
struct Pack {
  typedef T V __attribute__((vector_size(sizeof(T) * W)));
  typedef decltype(V{} > V{}) Mask;  // (GCC's comparison result: lanes of all ones or zeros)
  V v;
  Pack() = default;
  KOKKOS_FORCEINLINE_FUNCTION Pack(T a) { v = V{} + a; }  // every lane a
  static KOKKOS_FORCEINLINE_FUNCTION Pack of(V a) {
    Pack p;
    p.v = a;
    return p;
  }
};
template <class T, int W>
struct PackMask {
  typename Pack<T, W>::Mask m;
};

#define BAGNOLD_PACK_BINARY(op)                                                    \
  template <class T, int W>                                                        \
  KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> operator op(Pack<T, W> a, Pack<T, W> b) { \
    return Pack<T, W>::of(a.v op b.v);                                             \
  }
BAGNOLD_PACK_BINARY(+)
BAGNOLD_PACK_BINARY(-)
BAGNOLD_PACK_BINARY(*)
BAGNOLD_PACK_BINARY(/)
#undef BAGNOLD_PACK_BINARY
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> operator-(Pack<T, W> a) {
  return Pack<T, W>::of(-a.v);
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W>& operator+=(Pack<T, W>& a, Pack<T, W> b) {
  a.v += b.v;
  return a;
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W>& operator-=(Pack<T, W>& a, Pack<T, W> b) {
  a.v -= b.v;
  return a;
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION PackMask<T, W> operator>(Pack<T, W> a, Pack<T, W> b) {
  return {a.v > b.v};
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> choose(PackMask<T, W> c, Pack<T, W> a, Pack<T, W> b) {
  return Pack<T, W>::of(c.m ? a.v : b.v);
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION bool any(PackMask<T, W> c) {
  bool r = false;
  for (int b = 0; b < W; ++b) r |= c.m[b] != 0;
  return r;
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> absolute(Pack<T, W> a) {
  return Pack<T, W>::of(a.v < T(0) ? -a.v : a.v);
}

template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> square_root(Pack<T, W> a) {
#if defined(__x86_64__) && defined(__AVX512F__)
  if constexpr (sizeof(a) == 64) {
    // (the zero-masked forms: the plain ones start from an undefined register, which GCC 12 warns
    // of at every use)
    if constexpr (sizeof(T) == 8)
      return Pack<T, W>::of((typename Pack<T, W>::V)_mm512_maskz_sqrt_pd(__mmask8(0xff), (__m512d)a.v));
    else
      return Pack<T, W>::of((typename Pack<T, W>::V)_mm512_maskz_sqrt_ps(__mmask16(0xffff), (__m512)a.v));
  }
#endif
#if defined(__x86_64__) && defined(__AVX__)
  if constexpr (sizeof(a) == 32) {
    if constexpr (sizeof(T) == 8)
      return Pack<T, W>::of((typename Pack<T, W>::V)_mm256_sqrt_pd((__m256d)a.v));
    else
      return Pack<T, W>::of((typename Pack<T, W>::V)_mm256_sqrt_ps((__m256)a.v));
  }
#endif
  Pack<T, W> r;  // other widths and targets: lane by lane (each correctly rounded all the same)
  for (int b = 0; b < W; ++b) r.v[b] = square_root(a.v[b]);
  return r;
}

template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> mul_add(Pack<T, W> a, Pack<T, W> b, Pack<T, W> c) {
#if defined(__x86_64__) && BAGNOLD_FUSED_MUL_ADD
  using V = typename Pack<T, W>::V;
#if defined(__AVX512F__)
  if constexpr (sizeof(a) == 64) {
    if constexpr (sizeof(T) == 8)
      return Pack<T, W>::of((V)_mm512_fmadd_pd((__m512d)a.v, (__m512d)b.v, (__m512d)c.v));
    else
      return Pack<T, W>::of((V)_mm512_fmadd_ps((__m512)a.v, (__m512)b.v, (__m512)c.v));
  }
#endif
  if constexpr (sizeof(a) == 32) {
    if constexpr (sizeof(T) == 8)
      return Pack<T, W>::of((V)_mm256_fmadd_pd((__m256d)a.v, (__m256d)b.v, (__m256d)c.v));
    else
      return Pack<T, W>::of((V)_mm256_fmadd_ps((__m256)a.v, (__m256)b.v, (__m256)c.v));
  }
  if constexpr (sizeof(a) == 16) {
    if constexpr (sizeof(T) == 8)
      return Pack<T, W>::of((V)_mm_fmadd_pd((__m128d)a.v, (__m128d)b.v, (__m128d)c.v));
    else
      return Pack<T, W>::of((V)_mm_fmadd_ps((__m128)a.v, (__m128)b.v, (__m128)c.v));
  }
#endif
  Pack<T, W> r;  // lane by lane, as the scalar form rounds
  for (int k = 0; k < W; ++k) r.v[k] = mul_add(a.v[k], b.v[k], c.v[k]);
  return r;
}
// each lane converted to To (W lanes in, W lanes out)
template <class To, class T, int W>
KOKKOS_FORCEINLINE_FUNCTION Pack<To, W> convert_lanes(Pack<T, W> a) {
  return Pack<To, W>::of(__builtin_convertvector(a.v, typename Pack<To, W>::V));
}
// W consecutive values from memory, and back
template <int W, class T>
KOKKOS_FORCEINLINE_FUNCTION Pack<T, W> load_lanes(const T* p) {
  Pack<T, W> r;
  __builtin_memcpy(&r.v, p, sizeof r.v);
  return r;
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION void store_lanes(T* p, Pack<T, W> a) {
  __builtin_memcpy(p, &a.v, sizeof a.v);
}

template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION T lane(const Pack<T, W>& a, int b) {
  return a.v[b];
}
template <class T, int W>
KOKKOS_FORCEINLINE_FUNCTION void set_lane(Pack<T, W>& a, int b, T value) {
  a.v[b] = value;
}

template <class T>
using Lanes = Pack<T, pack_width<T>()>;
template <class T>
constexpr int lanes_of = pack_width<T>();
#else
template <class T>
using Lanes = T;
template <class T>
constexpr int lanes_of = 1;
#endif

// d0² + d1² + d2² with its multiply-adds written out (mul_add): one rounding order for a scalar
// and a pack alike (the skin check, the neighbor search's distance test, and the force loop's
// contact test and overlap, which must agree: kernels/ContactForces.hpp)
template <class T>
KOKKOS_FORCEINLINE_FUNCTION T squared_distance(const T d0, const T d1, const T d2) {
  return mul_add(d2, d2, mul_add(d0, d0, d1 * d1));
}

template <class C, class T>
KOKKOS_FORCEINLINE_FUNCTION Vec3T<T> choose(C c, Vec3T<T> a, Vec3T<T> b) {
  return {choose(c, a.x, b.x), choose(c, a.y, b.y), choose(c, a.z, b.z)};
}
template <class T>
KOKKOS_FORCEINLINE_FUNCTION auto lane(const Vec3T<T>& a, int b) {
  return Vec3T<decltype(lane(a.x, b))>{lane(a.x, b), lane(a.y, b), lane(a.z, b)};
}
template <class T, class S>
KOKKOS_FORCEINLINE_FUNCTION void set_lane(Vec3T<T>& a, int b, Vec3T<S> value) {
  set_lane(a.x, b, value.x);
  set_lane(a.y, b, value.y);
  set_lane(a.z, b, value.z);
}

}  // namespace bagnold
