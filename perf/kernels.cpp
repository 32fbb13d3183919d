// Google Benchmark of one time step's kernels on LAMMPS's bench/in.chute (32 000 grains, Model L3,
// after 100 steps so that contacts carry history), on the OpenMP backend with OMP_NUM_THREADS
// threads; and this machine's memory bandwidth (out of cache, and at the benchmark's working-set
// size) and FMA rate, the floor perf/cpu_vs_lammps sets bagnold against. Whole runs, with every
// phase and the rebuilds, are `bagnold run` (summary.txt); this program isolates the kernels.
#include <benchmark/benchmark.h>

#include <memory>

#include "engine/ForceDispatch.hpp"
#include "scene/InitialState.hpp"
#include "engine/Simulation.hpp"
#include "io/LammpsData.hpp"

namespace {

using namespace bagnold;
using Space = Kokkos::OpenMP;
using M = Space::memory_space;
// in.chute's effects: friction with history, spins, no tangential damping, LAMMPS conventions
using Fx = Effects<3, true, true, false, LeverArm::Radius, HistoryUpdate::Lammps, true, Precision::Double>;

struct Bench {
  Scene scene;
  std::unique_ptr<Simulation<Space>> half, full, scratch;  // scratch: the integrate kernels move it
};

Bench& bench() {
  static Bench* b = [] {
    auto* made = new Bench;
    made->scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
    const HostParticles initial = read_lammps_data(made->scene.particles.lammps_data);
    for (auto [kind, sim] :
         {std::pair{NeighborListKind::Half, &made->half}, std::pair{NeighborListKind::Full, &made->full},
          std::pair{NeighborListKind::Half, &made->scratch}}) {
      made->scene.run.neighbor_list = kind;
      *sim = std::make_unique<Simulation<Space>>(made->scene, initial);
      (*sim)->run(100);
    }
    return made;
  }();
  return *b;
}

void per_grain(benchmark::State& st, int grains) {
  st.counters["grains_per_s"] = benchmark::Counter(grains, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Forces(benchmark::State& st) {
  Simulation<Space>& sim = st.range(0) ? *bench().half : *bench().full;
  SimulationState<Space>& s = sim.state();
  const LinearSpringDashpot law{dispatch::parameters(bench().scene.contact)};
  for (auto _ : st) {
    compute_contact_forces<Fx>(s.space, law, s.particles, s.list, s.gravity, s.dt, true);
    s.space.fence();
  }
  per_grain(st, s.particles.n_owned);
  st.counters["slots_per_grain"] = double(s.list.n_slots) / s.particles.n_owned;
}
BENCHMARK(BM_Forces)->ArgName("half")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Whole steps (rebuilds as they fall due) on the scratch simulation, with the force phase's share
// from the step's own timer: the force loop as it runs between the other phases, against
// BM_Forces' repeated calls on one unchanging state.
void BM_Step(benchmark::State& st) {
  Simulation<Space>& sim = *bench().scratch;
  const auto before = sim.timers();
  const int builds = sim.neighbor_builds();
  long steps = 0;
  for (auto _ : st) {
    sim.step(nullptr, /*leave_kick=*/true);  // as `bagnold run` steps between outputs
    ++steps;
  }
  sim.finish_kick();
  const auto& after = sim.timers();
  auto ms_per_step = [&](Phase p) {
    const int k = static_cast<int>(p);
    return 1e3 * (after.seconds[k] - before.seconds[k]) / double(steps);
  };
  st.counters["forces_ms"] = ms_per_step(Phase::Forces);
  st.counters["neighbors_ms"] = ms_per_step(Phase::Neighbors);
  st.counters["ghosts_ms"] = ms_per_step(Phase::Ghosts);
  st.counters["rebuilds"] = sim.neighbor_builds() - builds;
  per_grain(st, sim.state().particles.n_owned);
}
BENCHMARK(BM_Step)->Unit(benchmark::kMillisecond)->Iterations(500);

// Binning and list build at unchanged positions (the list comes out the same, so the history
// still fits it); the rebuild's sort, ghost exchange and history merge are in `bagnold run`.
void BM_NeighborBuild(benchmark::State& st) {
  Simulation<Space>& sim = st.range(0) ? *bench().half : *bench().full;
  SimulationState<Space>& s = sim.state();
  for (auto _ : st) {
    bin_particles<3>(s.space, s.particles, s.ghost_cut, s.bins);
    build_neighbor_list<3>(s.space, s.particles, s.bins, s.skin, s.list);
    s.space.fence();
  }
  per_grain(st, s.particles.n_owned);
}
BENCHMARK(BM_NeighborBuild)->ArgName("half")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// One of the velocity-Verlet kernels on the scratch simulation (they move its grains).
template <class Kernel>
void integrate(benchmark::State& st, Kernel kernel) {
  SimulationState<Space>& s = bench().scratch->state();
  const VelocityVerlet<3, true, M> verlet(s.particles, s.dt, s.inertia_factor);
  for (auto _ : st) {
    kernel(verlet, s);
    s.space.fence();
  }
  per_grain(st, s.particles.n_owned);
}

void BM_HalfKick(benchmark::State& st) {
  integrate(st, [](const auto& verlet, auto& s) { verlet.half_kick(s.space, s.particles.n_owned); });
}
BENCHMARK(BM_HalfKick)->Unit(benchmark::kMicrosecond);

void BM_Drift(benchmark::State& st) {
  integrate(st, [](const auto& verlet, auto& s) { verlet.drift(s.space, s.particles.n_owned); });
}
BENCHMARK(BM_Drift)->Unit(benchmark::kMicrosecond);

// STREAM triad a = b + s c: bytes read and written per second. "dram": 3 x 128 MiB, far beyond
// any cache; "working_set": 3 x 3.2 MB, about what one step of the benchmark touches.
void stream(benchmark::State& st, int n) {
  Kokkos::View<double*, M> a("a", n), b("b", n), c("c", n);
  Kokkos::deep_copy(b, 1.0);
  Kokkos::deep_copy(c, 2.0);
  for (auto _ : st) {
    Kokkos::parallel_for(
        "Perf::stream_triad", Kokkos::RangePolicy<Space>(0, n),
        KOKKOS_LAMBDA(const int i) { a(i) = b(i) + 0.5 * c(i); });
    Kokkos::fence();
  }
  st.SetBytesProcessed(static_cast<int64_t>(st.iterations()) * 3 * 8 * n);
}

// Independent fused multiply-adds in registers: the arithmetic peak of the threads in use.
void BM_Fma(benchmark::State& st) {
  const int threads = Space::concurrency();
  constexpr int kLanes = 64;  // enough independent chains to hide the FMA latency at any vector width
  constexpr int kRepeat = 4096;
  Kokkos::View<double*, M> sink("sink", threads);
  for (auto _ : st) {
    Kokkos::parallel_for(
        "Perf::fma", Kokkos::RangePolicy<Space>(0, threads), KOKKOS_LAMBDA(const int t) {
          double acc[kLanes];
          for (int l = 0; l < kLanes; ++l) acc[l] = 1.0 + 1e-3 * (l + t);
          for (int r = 0; r < kRepeat; ++r) {
#pragma omp simd
            for (int l = 0; l < kLanes; ++l) acc[l] = acc[l] * 0.999999 + 1e-7;
          }
          double total = 0;
          for (int l = 0; l < kLanes; ++l) total += acc[l];
          sink(t) = total;
        });
    Kokkos::fence();
  }
  benchmark::DoNotOptimize(sink.data());
  st.counters["flops"] =
      benchmark::Counter(2.0 * kLanes * kRepeat * threads, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_Fma)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard kokkos(argc, argv);
  benchmark::RegisterBenchmark("Stream/dram", [](benchmark::State& st) {
    stream(st, 1 << 24);
  })->Unit(benchmark::kMillisecond);
  benchmark::RegisterBenchmark("Stream/working_set", [](benchmark::State& st) {
    stream(st, 400000);
  })->Unit(benchmark::kMicrosecond);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
