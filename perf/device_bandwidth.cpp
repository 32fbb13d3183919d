// This machine's memory bandwidth as bagnold's kernels see it: STREAM-like copy, triad and
// read-only sum over Kokkos Views in the default execution space (the GPU in a CUDA build, the
// host threads otherwise). The floor of perf/gpu sets bytes per grain-step against the best triad.
//
//   device_bandwidth [--doubles N] [--repeat R] [--config]
// prints one JSON object: {"space": ..., "doubles": N, "copy_GBps": ..., "triad_GBps": ..., ...}
// Bytes counted are those read plus those written (no write-allocate traffic).
#include <Kokkos_Core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <string>

namespace {

using Space = Kokkos::DefaultExecutionSpace;
using Array = Kokkos::View<double*, Space::memory_space>;

// Device lambdas may not sit inside host lambdas (nvcc), so each kernel is a named function.
using Range = Kokkos::RangePolicy<Space>;

void copy(const Array& a, const Array& b) {
  Kokkos::parallel_for(
      "Perf::copy", Range(0, a.extent(0)), KOKKOS_LAMBDA(const long i) { a(i) = b(i); });
}

void triad(const Array& a, const Array& b, const Array& c) {
  const double scale = 0.5;
  Kokkos::parallel_for(
      "Perf::triad", Range(0, a.extent(0)), KOKKOS_LAMBDA(const long i) { a(i) = b(i) + scale * c(i); });
}

double read(const Array& b) {
  double total = 0.0;
  Kokkos::parallel_reduce(
      "Perf::read", Range(0, b.extent(0)), KOKKOS_LAMBDA(const long i, double& sum) { sum += b(i); }, total);
  return total;
}

void fill(const Array& a, const Array& b, const Array& c) {
  Kokkos::parallel_for(
      "Perf::fill", Range(0, a.extent(0)), KOKKOS_LAMBDA(const long i) {
        a(i) = 0.0;
        b(i) = 1.0 + 1e-9 * double(i % 1000);
        c(i) = 2.0;
      });
}

// Best of `repeat` timed calls, after one untimed call (first touch, one-time launch costs).
template <class Kernel>
double best_seconds(int repeat, Kernel&& kernel) {
  kernel();
  Kokkos::fence();
  double best = 1e300;
  for (int r = 0; r < repeat; ++r) {
    Kokkos::Timer timer;
    kernel();
    Kokkos::fence();
    best = std::min(best, timer.seconds());
  }
  return best;
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "device_bandwidth: %s\nusage: device_bandwidth [--doubles N] [--repeat R] [--config]\n", why);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  long n = 1L << 27;  // 1 GiB per array: far past any cache
  int repeat = 20;
  bool config = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--doubles" && i + 1 < argc) {
      n = std::atol(argv[++i]);
      if (n <= 0) usage("--doubles must be positive");
    } else if (arg == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
      if (repeat <= 0) usage("--repeat must be positive");
    } else if (arg == "--config") {
      config = true;
    } else if (arg.rfind("--kokkos", 0) != 0) {
      usage(("unknown argument '" + arg + "'").c_str());
    }
  }
  Kokkos::initialize(argc, argv);
  {
    if (config) Kokkos::print_configuration(std::cerr, true);
    Array a("Perf::a", n), b("Perf::b", n), c("Perf::c", n);
    fill(a, b, c);
    const double copy_s = best_seconds(repeat, [&] { copy(a, b); });
    const double triad_s = best_seconds(repeat, [&] { triad(a, b, c); });
    double total = 0.0;
    const double read_s = best_seconds(repeat, [&] { total = read(b); });
    // The sum is known in closed form: a wrong kernel must not report a bandwidth.
    double expected = 0.0;
    for (long r = 0; r < 1000; ++r) expected += (n / 1000 + (r < n % 1000 ? 1 : 0)) * (1.0 + 1e-9 * double(r));
    if (std::abs(total - expected) > 1e-9 * expected) {
      std::fprintf(stderr, "device_bandwidth: read-sum %.17g differs from %.17g\n", total, expected);
      return 1;
    }
    const double bytes = 8.0 * double(n);
    std::printf(
        "{\"space\": \"%s\", \"doubles\": %ld, \"repeat\": %d, \"copy_GBps\": %.1f, \"triad_GBps\": %.1f, "
        "\"read_GBps\": %.1f}\n",
        Space::name(), n, repeat, 2 * bytes / copy_s * 1e-9, 3 * bytes / triad_s * 1e-9, bytes / read_s * 1e-9);
  }
  Kokkos::finalize();
  return 0;
}
