// Times every OpenMP parallel region of a program, per thread, with no change to the program:
//   gcc -O2 -shared -fPIC -fopenmp -o omp_regions.so perf/probes/omp_regions.c -ldl
//   LD_PRELOAD=./omp_regions.so OMP_REGIONS_OUT=regions.txt build/bagnold run ...
// For each region (by its outlined function's address; `nm -C build/bagnold` or addr2line names it
// after subtracting the load address) it prints the calls, the master's wall time inside the
// region, the time each of threads 0 and 1 spent in its share, and the master's idle time just
// before the region (gaps under 1 ms, i.e. inside the time step). A region whose wall time is well
// above its slowest share pays for its fork and join; two shares that differ show an imbalance;
// shares whose sum exceeds the one-thread run's time show work that got dearer on two threads.
// Kokkos's OpenMP backend enters every kernel through GOMP_parallel (libgomp), which is what this
// wraps; it expects the regions to be entered from one thread, as Kokkos does. Used for
// perf/README.md's 2026-12-18 analysis of the 2-thread speed-up.
#define _GNU_SOURCE
#include <dlfcn.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef void (*parallel_fn)(void (*)(void*), void*, unsigned, unsigned);
enum { kMaxRegions = 512, kThreads = 2 };

static double seconds_now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

static void* region_fn[kMaxRegions];
static long calls[kMaxRegions];
static double wall[kMaxRegions], share[kMaxRegions][kThreads], idle_before[kMaxRegions];
static int n_regions = 0;
static double last_end = 0;

struct call { void (*fn)(void*); void* data; double share[kThreads]; };

static void timed_share(void* p) {
  struct call* c = p;
  const double a = seconds_now();
  c->fn(c->data);
  const double b = seconds_now();
  const int id = omp_get_thread_num();
  if (id < kThreads) c->share[id] = b - a;
}

void GOMP_parallel(void (*fn)(void*), void* data, unsigned n_threads, unsigned flags) {
  static parallel_fn real = 0;
  if (!real) real = (parallel_fn)dlsym(RTLD_NEXT, "GOMP_parallel");
  int k = 0;
  while (k < n_regions && region_fn[k] != (void*)fn) ++k;
  if (k == n_regions) {
    if (n_regions == kMaxRegions) { real(fn, data, n_threads, flags); return; }
    region_fn[n_regions++] = (void*)fn;
  }
  struct call c = {fn, data, {0, 0}};
  const double a = seconds_now();
  if (last_end > 0 && a - last_end < 1e-3) idle_before[k] += a - last_end;
  real(timed_share, &c, n_threads, flags);
  const double b = seconds_now();
  last_end = b;
  ++calls[k];
  wall[k] += b - a;
  for (int t = 0; t < kThreads; ++t) share[k][t] += c.share[t];
}

__attribute__((destructor)) static void report(void) {
  const char* path = getenv("OMP_REGIONS_OUT");
  FILE* f = path ? fopen(path, "w") : stderr;
  if (!f) return;
  fprintf(f, "# region calls wall_s thread0_s thread1_s master_idle_before_s (regions of 1 ms or more in all)\n");
  for (int k = 0; k < n_regions; ++k)
    if (wall[k] >= 1e-3)
      fprintf(f, "%p %ld %.4f %.4f %.4f %.4f\n", region_fn[k], calls[k], wall[k], share[k][0], share[k][1], idle_before[k]);
  if (path) fclose(f);
}
