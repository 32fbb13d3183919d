// What a cache line costs when the other core wrote it last, on a 2-core machine:
//   g++ -O2 -pthread -o core_to_core perf/probes/core_to_core.cpp && ./core_to_core
// 1. Round trip: two threads, pinned to cpus 0 and 1, hand one line back and forth (the latency of
//    a line's move between the two cores, twice).
// 2. A buffer written by cpu 0, then read and written by cpu 1 line by line (in order, and in a
//    random order of independent accesses), against the same pass over lines cpu 1 wrote itself:
//    the throughput cost per line of data that crosses from one core to the other.
// On the machine of perf/README.md's 2026-12-18 runs (a 2-vCPU VM on AMD EPYC, Zen 5) the round
// trip took 466-503 ns: the two vCPUs do not share a core complex, so every line that one thread
// writes and the other reads crosses between caches.
#include <pthread.h>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <random>
#include <thread>
#include <vector>

namespace {
void pin_to(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
}
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double round_trip_ns() {
  alignas(64) static std::atomic<int> ball{0};
  const int n = 1000000;
  std::thread other([&] {
    pin_to(1);
    for (int i = 0; i < n; ++i) {
      while (ball.load(std::memory_order_acquire) != 2 * i + 1) {}
      ball.store(2 * i + 2, std::memory_order_release);
    }
  });
  pin_to(0);
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) {
    ball.store(2 * i + 1, std::memory_order_release);
    while (ball.load(std::memory_order_acquire) != 2 * i + 2) {}
  }
  const double s = seconds_since(t0);
  other.join();
  return s / n * 1e9;
}

// ns per line for cpu 1's pass over lines cpu 0 wrote last, and over lines cpu 1 wrote last
std::pair<double, double> crossing_ns(size_t bytes, bool random_order) {
  const size_t n_lines = bytes / 64;
  std::vector<double> buffer(n_lines * 8, 1.0);
  std::vector<unsigned> order(n_lines);
  std::iota(order.begin(), order.end(), 0u);
  if (random_order) std::shuffle(order.begin(), order.end(), std::mt19937(3));
  auto pass = [&] {
    for (size_t q = 0; q < n_lines; ++q) buffer[8 * size_t(order[q])] += 1.0;
  };
  std::atomic<int> turn{0};
  const int rounds = 400;
  double remote = 0, local = 0;
  std::thread reader([&] {
    pin_to(1);
    for (int r = 0; r < rounds; ++r) {
      while (turn.load() != 2 * r + 1) {}
      auto t0 = std::chrono::steady_clock::now();
      pass();
      remote += seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      pass();
      local += seconds_since(t0);
      turn.store(2 * r + 2);
    }
  });
  pin_to(0);
  for (int r = 0; r < rounds; ++r) {
    while (turn.load() != 2 * r) {}
    pass();
    turn.store(2 * r + 1);
  }
  reader.join();
  const double lines = double(n_lines) * rounds;
  return {remote / lines * 1e9, local / lines * 1e9};
}
}  // namespace

int main() {
  std::printf("round trip of one line between cpu 0 and cpu 1: %.0f ns\n", round_trip_ns());
  for (const bool random_order : {false, true})
    for (const size_t kb : {64, 256, 1024, 4096}) {
      const auto [remote, local] = crossing_ns(kb * 1024, random_order);
      std::printf("%4zu KB, %s: %.1f ns per line written last by the other core, %.1f ns by this one\n", kb,
                  random_order ? "random order" : "in order    ", remote, local);
    }
}
