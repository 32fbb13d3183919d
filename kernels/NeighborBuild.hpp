#pragma once
// Neighbor build: cell binning of all local particles, then a Verlet list built in one candidate
// search with overflow detection and retry: a row is never truncated. Rows are sorted
// by partner global id, which makes the history carry-over a merge and the force sums independent
// of the thread count. The dimension is a compile-time parameter (2D bins only in x and z).
#include "GroupByKey.hpp"
#include "NeighborList.hpp"
#include "Pack.hpp"
#include "Particles.hpp"
#include "Vec3.hpp"

namespace bagnold {

template <class MemorySpace>
struct CellBins {
  Kokkos::View<int*, MemorySpace> cell_of;    // cell of each local particle
  Kokkos::View<int*, MemorySpace> count;      // particles per cell
  Kokkos::View<int*, MemorySpace> start;      // first slot of each cell in `particles`
  Kokkos::View<int*, MemorySpace> particles;  // local indices grouped by cell
  // Copies in cell order (x, y, z, radius; the half list's key), so that a candidate scan reads
  // memory in sequence instead of jumping through unsorted particle arrays.
  Kokkos::View<double* [4], MemorySpace> binned_xr;
  // gid of an owned moving particle (a half list keeps the pair only in the smaller gid's row);
  // the largest GlobalId for ghosts and frozen ones, whose pairs every moving row keeps
  Kokkos::View<GlobalId*, MemorySpace> binned_key;
  double lo[3] = {0, 0, 0};
  double inv_width[3] = {1, 1, 1};
  int n[3] = {1, 1, 1};
  int n_cells() const { return n[0] * n[1] * n[2]; }
};

namespace detail {

struct Bounds {
  double lo[3], hi[3];
};

// Bounding box of the first n positions.
template <class ExecSpace, class PositionView>
Bounds bounds(const ExecSpace& space, const PositionView& x, int n) {
  Bounds b{};
  double lo0, lo1, lo2, hi0, hi1, hi2;
  Kokkos::parallel_reduce(
      "NeighborBuild::bounds", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(const int i, double& a0, double& a1, double& a2, double& b0, double& b1, double& b2) {
        a0 = x(i, 0) < a0 ? x(i, 0) : a0;
        a1 = x(i, 1) < a1 ? x(i, 1) : a1;
        a2 = x(i, 2) < a2 ? x(i, 2) : a2;
        b0 = x(i, 0) > b0 ? x(i, 0) : b0;
        b1 = x(i, 1) > b1 ? x(i, 1) : b1;
        b2 = x(i, 2) > b2 ? x(i, 2) : b2;
      },
      Kokkos::Min<double>(lo0), Kokkos::Min<double>(lo1), Kokkos::Min<double>(lo2), Kokkos::Max<double>(hi0),
      Kokkos::Max<double>(hi1), Kokkos::Max<double>(hi2));
  b.lo[0] = lo0;
  b.lo[1] = lo1;
  b.lo[2] = lo2;
  b.hi[0] = hi0;
  b.hi[1] = hi1;
  b.hi[2] = hi2;
  return b;
}

template <int Dim>
KOKKOS_INLINE_FUNCTION int cell_coordinate(double xd, double lo, double inv_width, int n) {
  int c = static_cast<int>((xd - lo) * inv_width);
  return c < 0 ? 0 : (c >= n ? n - 1 : c);  // clamping keeps far-flung grains correct, just slower
}

}  // namespace detail

// Bin every local particle (owned and ghost) into cells at least `cut` wide.
template <int Dim, class ExecSpace, class MemorySpace, Precision P>
void bin_particles(const ExecSpace& space, const Particles<MemorySpace, P>& p, double cut,
                   CellBins<MemorySpace>& bins) {
  const detail::Bounds b = detail::bounds(space, p.x, p.n_local());
  const int n_local = p.n_local();
  // Cap the cell count near a few per particle so an escaped grain cannot blow up the grid.
  const long max_cells = 4L * n_local + 64;
  long total = 1;
  for (int d = 0; d < 3; ++d) {
    const double range = b.hi[d] - b.lo[d];
    int n = (Dim == 2 && d == 1) ? 1 : static_cast<int>(range / cut);
    n = n < 1 ? 1 : n;
    if (d == 2 && total * n > max_cells)
      n = static_cast<int>(max_cells / total) > 0 ? static_cast<int>(max_cells / total) : 1;
    bins.n[d] = n;
    bins.lo[d] = b.lo[d];
    bins.inv_width[d] = range > 0 ? n / range * (1.0 - 1e-12) : 0.0;
    total *= n;
  }
  const int n_cells = bins.n_cells();
  if (static_cast<int>(bins.cell_of.extent(0)) < n_local) {
    const int cap = n_local + n_local / 8;
    bins.cell_of = Kokkos::View<int*, MemorySpace>("CellBins::cell_of", cap);
    bins.binned_xr = Kokkos::View<double* [4], MemorySpace>(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "CellBins::binned_xr"), cap);
    bins.binned_key = Kokkos::View<GlobalId*, MemorySpace>(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "CellBins::binned_key"), cap);
  }
  const auto x = p.x;
  const auto cell_of = bins.cell_of;
  const double lo0 = bins.lo[0], lo1 = bins.lo[1], lo2 = bins.lo[2];
  const double iw0 = bins.inv_width[0], iw1 = bins.inv_width[1], iw2 = bins.inv_width[2];
  const int n0 = bins.n[0], n1 = bins.n[1], n2 = bins.n[2];
  Kokkos::parallel_for(
      "NeighborBuild::assign_cells", Kokkos::RangePolicy<ExecSpace>(space, 0, n_local), KOKKOS_LAMBDA(const int i) {
        const int cx = detail::cell_coordinate<Dim>(x(i, 0), lo0, iw0, n0);
        const int cy = Dim == 3 ? detail::cell_coordinate<Dim>(x(i, 1), lo1, iw1, n1) : 0;
        const int cz = detail::cell_coordinate<Dim>(x(i, 2), lo2, iw2, n2);
        cell_of(i) = (cz * n1 + cy) * n0 + cx;
      });
  group_by_key(space, bins.cell_of, n_local, n_cells, bins.count, bins.start, bins.particles);
  const auto particles = bins.particles;
  const auto radius = p.radius;
  const auto frozen = p.frozen;
  const auto xr = bins.binned_xr;
  const auto binned_key = bins.binned_key;
  const auto gid = p.gid;
  const int n_owned = p.n_owned;
  Kokkos::parallel_for(
      "NeighborBuild::copy_in_cell_order", Kokkos::RangePolicy<ExecSpace>(space, 0, n_local),
      KOKKOS_LAMBDA(const int k) {
        const int i = particles(k);
        xr(k, 0) = x(i, 0);
        xr(k, 1) = x(i, 1);
        xr(k, 2) = x(i, 2);
        xr(k, 3) = radius(i);
        binned_key(k) = i < n_owned && !frozen(i) ? gid(i) : GlobalId(INT64_MAX);
      });
}

namespace detail {

#if BAGNOLD_HOST_PACKS && defined(__AVX512F__)
#define BAGNOLD_SEARCH_IN_LANES 1
// Eight candidates k .. k+7 of the search (n_left of them ahead) tested as one pack against
// grain i, with the scalar test's arithmetic: the kept ones, in candidate order, written from
// row[n] on, never past row[stride]; returns n plus the number kept (counted past the stride too,
// so that an overflow is seen). xr holds x, y, z, R of each binned candidate, four doubles a row.
inline int candidates_in_lanes(const double* xr, const int* candidate, const GlobalId* key, const int k,
                               const int n_left, const Vec3 xi, const double ri, const double skin, const int i,
                               const GlobalId gi, int* row, const int n, const int stride) {
  // lanes in use; the four loads of two candidates each take four lanes per candidate
  auto first = [](int m) { return m >= 8 ? __mmask8(0xff) : __mmask8((1u << m) - 1); };
  auto pair_of = [](int m) { return m >= 2 ? __mmask8(0xff) : m == 1 ? __mmask8(0x0f) : __mmask8(0); };
  const __mmask8 live = first(n_left);
  const double* p = xr + 4L * k;
  const __m512d a0 = _mm512_maskz_loadu_pd(pair_of(n_left), p), a1 = _mm512_maskz_loadu_pd(pair_of(n_left - 2), p + 8);
  const __m512d a2 = _mm512_maskz_loadu_pd(pair_of(n_left - 4), p + 16),
                a3 = _mm512_maskz_loadu_pd(pair_of(n_left - 6), p + 24);
  // rows of (x, y, z, R) to one pack per column
  const __m512i low = _mm512_setr_epi64(0, 4, 8, 12, 1, 5, 9, 13), high = _mm512_setr_epi64(2, 6, 10, 14, 3, 7, 11, 15);
  const __m512d xy0 = _mm512_permutex2var_pd(a0, low, a1), zr0 = _mm512_permutex2var_pd(a0, high, a1);
  const __m512d xy1 = _mm512_permutex2var_pd(a2, low, a3), zr1 = _mm512_permutex2var_pd(a2, high, a3);
  // (the zero-masked shuffles: the plain ones start from an undefined register, which GCC 12 warns of)
  const __m512d x = _mm512_maskz_shuffle_f64x2(0xff, xy0, xy1, 0x44),
                y = _mm512_maskz_shuffle_f64x2(0xff, xy0, xy1, 0xee);
  const __m512d z = _mm512_maskz_shuffle_f64x2(0xff, zr0, zr1, 0x44),
                r = _mm512_maskz_shuffle_f64x2(0xff, zr0, zr1, 0xee);
  const __m512d cut = _mm512_add_pd(_mm512_add_pd(_mm512_set1_pd(ri), r), _mm512_set1_pd(skin));
  const __m512d dx = _mm512_sub_pd(_mm512_set1_pd(xi.x), x), dy = _mm512_sub_pd(_mm512_set1_pd(xi.y), y);
  const __m512d dz = _mm512_sub_pd(_mm512_set1_pd(xi.z), z);
  const __m512d d2 =
      _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy)));  // squared_distance, as the scalar test
  __mmask8 keep = _mm512_mask_cmp_pd_mask(live, d2, _mm512_mul_pd(cut, cut), _CMP_LT_OQ);
  const __m256i j = _mm256_maskz_loadu_epi32(live, candidate + k);
  keep &= _mm256_cmpneq_epi32_mask(j, _mm256_set1_epi32(i));
  keep &= _mm512_cmpgt_epi64_mask(_mm512_maskz_loadu_epi64(live, key + k), _mm512_set1_epi64(gi));
  if (n < stride) _mm256_mask_storeu_epi32(row + n, first(stride - n), _mm256_maskz_compress_epi32(keep, j));
  return n + __builtin_popcount(unsigned(keep));
}
#endif

}  // namespace detail

// Build the list of rows for owned moving particles (full or half, kernels/NeighborList.hpp);
// frozen particles get empty rows.
// A build is a search and a compaction. The search writes each row into a padded scratch table
// of `row_capacity` slots; a row that does not fit raises the overflow count, and the search is
// retried with room for the longest row (never truncated). The candidate scan has no branch on
// its outcome. Afterwards the bins are no longer needed (the caller may free them before the
// compaction allocates the rows: peak memory). Returns the longest row.
template <int Dim, class ExecSpace, class MemorySpace, Precision P>
int search_neighbor_rows(const ExecSpace& space, const Particles<MemorySpace, P>& p, const CellBins<MemorySpace>& bins,
                         double skin, NeighborList<MemorySpace, P>& list) {
  const int n_owned = p.n_owned;
  if (static_cast<int>(list.offsets.extent(0)) < n_owned + 1)
    list.offsets = Kokkos::View<int*, MemorySpace>("NeighborList::offsets", n_owned + 1);
  const auto offsets = list.offsets;
  const auto x = p.x;
  const auto radius = p.radius;
  const auto frozen = p.frozen;
  const auto gid = p.gid;
  const bool half = list.half;
  const auto cell_of = bins.cell_of;
  const auto start = bins.start;
  const auto cell_particles = bins.particles;
  const auto xr = bins.binned_xr;
  const auto binned_key = bins.binned_key;
  const int n0 = bins.n[0], n1 = bins.n[1], n2 = bins.n[2];
#if BAGNOLD_SEARCH_IN_LANES
  // eight candidates at a time on hosts with AVX-512, where the bins' rows are packed as declared
  const bool in_lanes = xr.stride_0() == 4;
#endif
  int longest = 0;
  for (;;) {
    const int stride = list.row_capacity;
    const int pitch =
        stride + 1;  // one spare slot per row takes the writes of rejected candidates once the row is full
    if (static_cast<long>(list.padded.extent(0)) < static_cast<long>(n_owned) * pitch)
      list.padded =
          Kokkos::View<int*, MemorySpace>(Kokkos::view_alloc(Kokkos::WithoutInitializing, "NeighborList::padded"),
                                          static_cast<size_t>(n_owned) * pitch);
    const auto padded = list.padded;
    Kokkos::parallel_reduce(
        "NeighborBuild::search", Kokkos::RangePolicy<ExecSpace>(space, 0, n_owned),
        KOKKOS_LAMBDA(const int i, int& max_row) {
          int n = 0;
          if (!frozen(i)) {  // (so a frozen-frozen pair never arises)
            const long row = static_cast<long>(i) * pitch;
            const GlobalId gi = half ? gid(i) : -1;  // -1: a full list skips no partner
            const Vec3 xi = load(x, i);
            const double ri = radius(i);
            const int c = cell_of(i);
            const int cx = c % n0, cy = (c / n0) % n1, cz = c / (n0 * n1);
            for (int dz = -1; dz <= 1; ++dz) {
              const int z = cz + dz;
              if (z < 0 || z >= n2) continue;
              for (int dy = (Dim == 3 ? -1 : 0); dy <= (Dim == 3 ? 1 : 0); ++dy) {
                const int y = cy + dy;
                if (y < 0 || y >= n1) continue;
                // the three cells along x are adjacent in memory: one contiguous run of candidates
                const int cells_row = (z * n1 + y) * n0;
                const int first = start(cells_row + (cx > 0 ? cx - 1 : 0));
                const int last = start(cells_row + (cx + 1 < n0 ? cx + 1 : n0 - 1) + 1);
#if BAGNOLD_SEARCH_IN_LANES
                if (in_lanes) {
                  for (int k = first; k < last; k += 8)
                    n = detail::candidates_in_lanes(xr.data(), cell_particles.data(), binned_key.data(), k, last - k,
                                                    xi, ri, skin, i, gi, padded.data() + row, n, stride);
                  continue;
                }
#endif
                for (int k = first; k < last; ++k) {
                  // no branch on the outcome (about one candidate in six is kept): the slot is
                  // written either way and the count moves only for a kept one
                  const double cut = ri + xr(k, 3) + skin;
                  const double dx = xi.x - xr(k, 0), dy_ = xi.y - xr(k, 1), dz_ = xi.z - xr(k, 2);
                  const int j = cell_particles(k);
                  const bool keep = (squared_distance(dx, dy_, dz_) < cut * cut) & (j != i) & (binned_key(k) > gi);
                  padded(row + (n < stride ? n : stride)) = j;
                  n += keep ? 1 : 0;
                }
              }
            }
          }
          offsets(i) = n;
          max_row = n > max_row ? n : max_row;
        },
        Kokkos::Max<int>(longest));
    if (longest <= stride) break;
    list.row_capacity = longest + 4;  // overflow: room for the longest row, then search again
    ++list.regrowths;
  }
  return longest;
}

// The searched rows into compressed storage, each sorted by partner gid; the scratch table goes.
template <class ExecSpace, class MemorySpace, Precision P>
void compact_neighbor_rows(const ExecSpace& space, const Particles<MemorySpace, P>& p, int longest,
                           NeighborList<MemorySpace, P>& list) {
  const int n_owned = p.n_owned;
  const auto offsets = list.offsets;
  const auto gid = p.gid;
  int n_slots = 0;
  Kokkos::parallel_scan(
      "NeighborBuild::row_offsets", Kokkos::RangePolicy<ExecSpace>(space, 0, n_owned + 1),
      KOKKOS_LAMBDA(const int i, int& offset, const bool final) {
        const int n = i < n_owned ? offsets(i) : 0;
        if (final) offsets(i) = offset;
        offset += n;
      },
      n_slots);
  if (static_cast<int>(list.partners.extent(0)) < n_slots) {  // (a rebuild has freed the old slots: no slack)
    list.partners = Kokkos::View<int*, MemorySpace>();
    // (not zeroed: the compaction writes every slot of every row)
    list.partners = Kokkos::View<int*, MemorySpace>(
        Kokkos::view_alloc(Kokkos::WithoutInitializing, "NeighborList::partners"), n_slots + 64);
  }
  list.n_rows = n_owned;
  list.n_slots = n_slots;
  const auto partners = list.partners;
  const auto padded = list.padded;
  const int pitch = list.row_capacity + 1;  // the search's row pitch
  Kokkos::parallel_for(
      "NeighborBuild::compact", Kokkos::RangePolicy<ExecSpace>(space, 0, n_owned), KOKKOS_LAMBDA(const int i) {
        const int begin = offsets(i);
        const int end = offsets(i + 1);
        const long row = static_cast<long>(i) * pitch;
        constexpr int kShort = 32;
        if (end - begin <= kShort) {
          // the same insertion, on a local copy of the row with each partner's gid read once
          GlobalId keys[kShort];
          int rows[kShort];
          for (int n = 0; n < end - begin; ++n) {
            const int j = padded(row + n);
            const GlobalId g = gid(j);
            int k = n;
            for (; k > 0 && keys[k - 1] > g; --k) {
              keys[k] = keys[k - 1];
              rows[k] = rows[k - 1];
            }
            keys[k] = g;
            rows[k] = j;
          }
          for (int n = 0; n < end - begin; ++n) partners(begin + n) = rows[n];
          return;
        }
        for (int s = begin; s < end; ++s) {
          // insertion by global id keeps the row sorted
          const int j = padded(row + (s - begin));
          const GlobalId g = gid(j);
          int k = s;
          while (k > begin && gid(partners(k - 1)) > g) {
            partners(k) = partners(k - 1);
            --k;
          }
          partners(k) = j;
        }
      });
  // Scratch is not kept between builds (peak memory): the table goes, and the next one is sized
  // for this build's longest row with a margin (a longer row still retries).
  list.padded = Kokkos::View<int*, MemorySpace>();
  list.row_capacity = longest + 4;
  ++list.builds;
}

// Search and compaction in one call (tests and benchmarks; the time step frees the bins between).
template <int Dim, class ExecSpace, class MemorySpace, Precision P>
void build_neighbor_list(const ExecSpace& space, const Particles<MemorySpace, P>& p, const CellBins<MemorySpace>& bins,
                         double skin, NeighborList<MemorySpace, P>& list) {
  const int longest = search_neighbor_rows<Dim>(space, p, bins, skin, list);
  compact_neighbor_rows(space, p, longest, list);
}

}  // namespace bagnold
