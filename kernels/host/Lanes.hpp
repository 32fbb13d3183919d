#pragma once
// Host-only SIMD helpers of the half-list sweep (host/HalfListSweep.hpp): a prefetch hint and,
// where the compiler targets AVX2 and FMA, rows of packed Views loaded straight into lanes and
// pass 1's contact test four slots at a time. Nothing here is compiled for a device.
#include <cstdint>

#include "../Pack.hpp"
#include "../Vec3.hpp"

namespace bagnold::detail {

// a hint to load the line at p into cache (host compilers that have it; nothing elsewhere)
KOKKOS_FORCEINLINE_FUNCTION void prefetch(const void* p) {
#if defined(__GNUC__) && !defined(__CUDA_ARCH__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

#if BAGNOLD_HOST_PACKS && defined(__x86_64__) && defined(__AVX2__) && defined(__FMA__)
// AVX2 forms, in double, of the two passes' gathers: four slots' rows of x, v, ω and u_t loaded
// as vectors and turned into lanes in registers
#define BAGNOLD_AVX2_ROWS 1
// for each 4-bit mask: its set lanes in order (then lane 0 as filler), and one byte per lane
// holding the lane's bit (the touching flags of four slots)
struct LaneTables {
  int order[16][4];
  std::uint32_t bytes[16];
};
constexpr LaneTables make_lane_tables() {
  LaneTables t{};
  for (int m = 0; m < 16; ++m) {
    int n = 0;
    for (int b = 0; b < 4; ++b)
      if ((m >> b) & 1) {
        t.order[m][n++] = b;
        t.bytes[m] |= 1u << (8 * b);
      }
  }
  return t;
}
inline constexpr LaneTables lane_tables = make_lane_tables();

// Rows (x, y, z) of Views packed three doubles a row, for the four lanes of a pack: packed_row(p, i)
// is (p[3i], p[3i+1], p[3i+2], 0), and columns() turns four rows into the Vec3 whose lane b is
// row b. In registers: lanes set one by one went through the stack, each pack a load that waits
// for four stores it cannot forward from.
KOKKOS_FORCEINLINE_FUNCTION __m256d packed_row(const double* p, const int i) {
  return _mm256_maskload_pd(p + 3L * i, _mm256_setr_epi64x(-1, -1, -1, 0));
}
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> columns(const __m256d r0, const __m256d r1, const __m256d r2,
                                                           const __m256d r3) {
  using P = Pack<double, 4>;
  using V = P::V;
  const __m256d xz01 = _mm256_unpacklo_pd(r0, r1), y01 = _mm256_unpackhi_pd(r0, r1);
  const __m256d xz23 = _mm256_unpacklo_pd(r2, r3), y23 = _mm256_unpackhi_pd(r2, r3);
  return {P::of((V)_mm256_permute2f128_pd(xz01, xz23, 0x20)), P::of((V)_mm256_permute2f128_pd(y01, y23, 0x20)),
          P::of((V)_mm256_permute2f128_pd(xz01, xz23, 0x31))};
}
// lane b: row index[b] of p; and row own[b] minus row other[b] (x_i - x_j, v_i - v_j)
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> row_columns(const double* p, const int* index) {
  return columns(packed_row(p, index[0]), packed_row(p, index[1]), packed_row(p, index[2]), packed_row(p, index[3]));
}
KOKKOS_FORCEINLINE_FUNCTION Vec3T<Pack<double, 4>> row_difference_columns(const double* p, const int* own,
                                                                          const int* other) {
  auto difference = [&](const int b) { return _mm256_sub_pd(packed_row(p, own[b]), packed_row(p, other[b])); };
  return columns(difference(0), difference(1), difference(2), difference(3));
}

// Pass 1 of rows_in_two_passes four slots at a time (AVX2, positions and radii in double, x
// packed three doubles a row): slots k .. k+3 of the group (partners and touching from the
// group's first slot, row_of[k] each slot's row) tested with the scalar test's arithmetic, lane
// by lane (x_i - x_j, then squared_distance, then !(rsq >= (R_i + R_j)^2)); the contacts and
// the just opened slots appended in slot order, four lanes stored at once and the counts advanced
// by the lanes kept. Returns the slots done, a multiple of four; the caller tests the rest.
// Why: the scalar test took about 40 instructions and 18 cycles a slot on an AVX2 machine, a
// quarter of a 1-thread run (perf/README.md).
template <bool Friction>
inline int contact_tests_in_lanes(const double* x, const double* radius, const int* partners, const int* row_of,
                                  std::uint8_t* touching, const int s0, const int n, int* contact, int& n_contacts,
                                  int* opened, int& n_opened) {
  using P = Pack<double, 4>;
  auto kept_lanes = [](int m) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(lane_tables.order[m])); };
  int nc = n_contacts, no = n_opened;
  int k = 0;
  for (; k + 4 <= n; k += 4) {
    const int* j = partners + k;
    const int* i = row_of + k;
    const Vec3T<P> del = row_difference_columns(x, i, j);
    const __m256d rsq = (__m256d)squared_distance(del.x, del.y, del.z).v;
    const __m256d radsum = _mm256_add_pd(_mm256_setr_pd(radius[i[0]], radius[i[1]], radius[i[2]], radius[i[3]]),
                                         _mm256_setr_pd(radius[j[0]], radius[j[1]], radius[j[2]], radius[j[3]]));
    // (not >=, unordered true: a NaN counts as a contact, as in the scalar test)
    const int in_contact = _mm256_movemask_pd(_mm256_cmp_pd(rsq, _mm256_mul_pd(radsum, radsum), _CMP_NGE_UQ));
    // (nc <= k: the four lanes stay within the group's slots)
    _mm_storeu_si128(reinterpret_cast<__m128i*>(contact + nc),
                     _mm_add_epi32(_mm_set1_epi32(k), kept_lanes(in_contact)));
    nc += __builtin_popcount(unsigned(in_contact));
    if constexpr (Friction) {
      std::uint32_t flags;
      __builtin_memcpy(&flags, touching + k, 4);
      const int was = _mm_movemask_epi8(_mm_cmpeq_epi8(_mm_cvtsi32_si128(int(flags)), _mm_set1_epi8(1))) & 0xf;
      const int opened_now = was & ~in_contact;
      _mm_storeu_si128(reinterpret_cast<__m128i*>(opened + no),
                       _mm_add_epi32(_mm_set1_epi32(s0 + k), kept_lanes(opened_now)));
      no += __builtin_popcount(unsigned(opened_now));
      __builtin_memcpy(touching + k, &lane_tables.bytes[in_contact], 4);
    }
  }
  n_contacts = nc;
  n_opened = no;
  return k;
}

#endif

}  // namespace bagnold::detail
