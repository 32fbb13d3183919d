// Agreement with LAMMPS on its own chute benchmark (reference: a peer's output, kept in
// tests/data/lammps-bench-chute/ with its provenance). 1000 steps of bench/in.chute with the
// LAMMPS conventions; compared: ke_trans and ke_rot at steps 100 and 1000 with log.chute.ref,
// every atom's position at step 1000 with dump.step1000.gz. The chaos floor is the same
// comparison between two bagnold runs whose starting positions differ by up to 1e-13 d; each
// difference must meet the target or stay within a few times that floor.
#include <iostream>

#include "commands/LammpsCompare.hpp"
#include "TestHarness.hpp"
#include "io/LammpsData.hpp"

namespace bagnold::test {

template <class T>
class LammpsBenchmark : public ::testing::Test {};
TYPED_TEST_SUITE(LammpsBenchmark, Backends, BackendName);

namespace {

struct BenchRun {
  std::map<long, std::array<double, 2>> ke;
  DumpFrame final_state;
};

template <class ExecSpace>
BenchRun run_benchmark(double jitter) {
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  scene.particles.position_jitter = jitter;
  Simulation<ExecSpace> sim(scene, read_lammps_data(scene.particles.lammps_data));
  BenchRun out;
  for (long step = 0; step <= 1000; step += 100) {
    if (step > 0) sim.run(100);
    const ThermoRow t = sim.thermo();
    out.ke[step] = {t.ke_trans, t.ke_rot};
  }
  out.final_state = to_frame(sim.to_host(), sim.step_count());
  return out;
}

double rel(double a, double b) { return std::abs(a - b) / std::abs(b); }

}  // namespace

TYPED_TEST(LammpsBenchmark, MatchesLammpsWithinTargetOrChaosFloor) {
  const std::string ref = std::string(BAGNOLD_SOURCE_DIR) + "/tests/data/lammps-bench-chute/";
  const auto log = read_lammps_log_energies(ref + "log.chute.ref");
  const DumpFrame lammps_final = read_lammps_dump(ref + "dump.step1000.gz");
  const BenchRun run = run_benchmark<TypeParam>(0.0);
  const BenchRun perturbed = run_benchmark<TypeParam>(1e-13);

  struct Check {
    const char* what;
    double diff, floor, target;
  };
  std::vector<Check> checks;
  for (long step : {100L, 1000L}) {
    const auto& ours = run.ke.at(step);
    const auto& theirs = log.at(step);
    const auto& other = perturbed.ke.at(step);
    checks.push_back({step == 100 ? "ke_trans@100" : "ke_trans@1000", rel(ours[0], theirs[0]), rel(ours[0], other[0]),
                      step == 100 ? 1e-6 : 1e-5});
    checks.push_back({step == 100 ? "ke_rot@100" : "ke_rot@1000", rel(ours[1], theirs[1]), rel(ours[1], other[1]),
                      step == 100 ? 1e-4 : 1e-3});
  }
  const StateDifference vs_lammps = compare_states(run.final_state, lammps_final);
  const StateDifference floor = compare_states(run.final_state, perturbed.final_state);
  EXPECT_EQ(vs_lammps.missing, 0);
  EXPECT_EQ(vs_lammps.compared, 32000);
  checks.push_back({"rms_position@1000", vs_lammps.rms_position, floor.rms_position, 1e-6});

  for (const Check& c : checks) {
    std::cout << "  " << c.what << ": |bagnold - LAMMPS| = " << c.diff << ", chaos floor = " << c.floor
              << ", target = " << c.target << "\n";
    EXPECT_LE(c.diff, std::max(c.target, 5.0 * c.floor)) << c.what;
  }
  // The log and dump carry 10 and 12 significant digits: that is the resolution of the comparison.
  std::cout << "  max position difference: " << vs_lammps.max_position << " d\n";
}

// Full list: every force sum runs over a row sorted by partner id. Half list: rows run slab by
// slab in a fixed order of colours, slabs being cell columns, so each grain's sum has the same
// order whatever the thread count. Every particle update is independent of the others, so the
// trajectory is the same bits on every backend and thread count (reference: the Serial
// backend's run with the same kind of list).
// A GPU's compiler contracts a*b+c into one rounding (FMA) where the host's does not, so a device
// backend is held to the chaos floor instead (next test).
TYPED_TEST(LammpsBenchmark, TrajectoryIsBitwiseIndependentOfBackendAndThreads) {
  if constexpr (!host_backend<TypeParam>) GTEST_SKIP() << "device backend: see AgreesWithTheSerialRunToTheChaosFloor";
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  // a small skin, so that the steps cross several rebuilds in the mean flow's frame (about every
  // 25 steps; with the default skin the first comes after some 170: kernels/SkinFrame.hpp)
  scene.run.skin = 0.015;
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  for (NeighborListKind kind : {NeighborListKind::Half, NeighborListKind::Full}) {
    scene.run.neighbor_list = kind;
    Simulation<TypeParam> sim(scene, initial);
    Simulation<Kokkos::Serial> reference(scene, initial);
    sim.run(200);
    reference.run(200);
    EXPECT_GT(sim.neighbor_builds(), 3) << "the run must cross rebuilds (and re-sorts)";
    EXPECT_EQ(sim.state().list.half, kind == NeighborListKind::Half);
    const DumpFrame a = to_frame(sim.to_host(), 200), b = to_frame(reference.to_host(), 200);
    long differing = 0;
    for (const auto& [id, state] : a.atoms)
      if (state != b.atoms.at(id)) ++differing;
    EXPECT_EQ(differing, 0) << "grains whose state differs in any bit from the Serial run (half list: "
                            << (kind == NeighborListKind::Half) << ")";
  }
}

// A device backend against the Serial run after 1000 steps (reference: the chaos floor, the same
// difference between two Serial runs whose starting positions differ by up to 1e-13 d). The GPU
// rounds differently (FMA contraction, reduction order of the thermo sums), so its trajectory is
// one more member of the family of rounding-perturbed ones: its difference must be of the size
// of the floor's, not larger. Also: a half list, which needs a host backend, is refused here.
TYPED_TEST(LammpsBenchmark, AgreesWithTheSerialRunToTheChaosFloor) {
  if constexpr (host_backend<TypeParam>) {
    GTEST_SKIP() << "host backend: TrajectoryIsBitwiseIndependentOfBackendAndThreads holds it to every bit";
  } else {
    Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
    const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
    scene.run.neighbor_list = NeighborListKind::Half;
    EXPECT_THROW((Simulation<TypeParam>(scene, initial)), SceneError);
    scene.run.neighbor_list = NeighborListKind::Auto;
    const BenchRun device = run_benchmark<TypeParam>(0.0);
    const BenchRun serial = run_benchmark<Kokkos::Serial>(0.0);
    const BenchRun perturbed = run_benchmark<Kokkos::Serial>(1e-13);
    const StateDifference diff = compare_states(device.final_state, serial.final_state);
    const StateDifference floor = compare_states(perturbed.final_state, serial.final_state);
    EXPECT_EQ(diff.compared, 32000);
    std::cout << "  rms position at step 1000: |device - Serial| = " << diff.rms_position
              << ", chaos floor = " << floor.rms_position << "\n";
    EXPECT_GT(floor.rms_position, 0.0) << "the jitter must perturb the trajectory";
    EXPECT_LE(diff.rms_position, 5.0 * floor.rms_position);
    for (int k : {0, 1}) {
      const double d = rel(device.ke.at(1000)[k], serial.ke.at(1000)[k]);
      const double f = rel(perturbed.ke.at(1000)[k], serial.ke.at(1000)[k]);
      std::cout << "  " << (k == 0 ? "ke_trans" : "ke_rot") << "@1000: |device - Serial| = " << d
                << ", chaos floor = " << f << "\n";
      EXPECT_LE(d, 5.0 * f);
    }
  }
}

}  // namespace bagnold::test
