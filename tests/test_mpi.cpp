// One scene on many ranks, run under `mpirun -np 1|2|4` (tests/CMakeLists.txt). The reference is
// the same scene on one rank without MPI, run by the root: a brute-force reference for the
// decomposition. With the full list every grain's force is summed over its partners in global-id
// order, and every rank takes the rebuild decision from the same global maximum, so positions,
// velocities and spins must agree bit for bit on any rank count; sums over grains (energies) add
// the ranks' partial sums in another order and agree to rounding (1e-12 relative). The half list
// computes a pair that two ranks share on both, so it agrees with one rank to rounding instead.
#include <iostream>
#include <map>
#include <tuple>

#include "base/MessageChunks.hpp"
#include "io/Checkpoint.hpp"
#include "engine/BuildInitialState.hpp"
#include "engine/Decomposition.hpp"
#include "engine/ParticleMessages.hpp"
#include "TestHarness.hpp"
#include "io/LammpsData.hpp"

namespace bagnold::test {

template <class T>
class MpiRanks : public ::testing::Test {};
TYPED_TEST_SUITE(MpiRanks, Backends, BackendName);

namespace {

Comm world() { return MpiSession::launched_by_mpirun() ? Comm::world() : Comm::self(); }

// The full list: its force sums do not depend on which rank holds a pair (kernels/NeighborList.hpp).
Scene bench_scene(NeighborListKind kind = NeighborListKind::Full) {
  Scene scene = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/lammps-bench-chute.toml");
  scene.run.neighbor_list = kind;
  // a small skin, so that 100 steps cross several rebuilds (migrations, fits of the skin check's
  // frame over every rank) in the mean flow's frame; with the default skin the first comes after
  // some 170 (kernels/SkinFrame.hpp)
  scene.run.skin = 0.015;
  return scene;
}

struct State {
  std::map<GlobalId, std::array<double, 9>> grains;                        // x, v, omega
  std::map<std::pair<GlobalId, GlobalId>, std::array<double, 3>> history;  // (i, j) -> u_t of row i
};

State by_gid(const HostParticles& h) {
  State s;
  for (size_t i = 0; i < h.size(); ++i)
    s.grains[h.gid[i]] = {h.x[i][0], h.x[i][1],     h.x[i][2],     h.v[i][0],    h.v[i][1],
                          h.v[i][2], h.omega[i][0], h.omega[i][1], h.omega[i][2]};
  return s;
}

// Every rank's contact history as (gid, partner gid, u_t), gathered on the root.
template <class ExecSpace>
void add_history(Simulation<ExecSpace>& sim, State& s) {
  auto& st = sim.state();
  auto gid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), st.particles.gid);
  auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), st.list.offsets);
  auto partners = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), st.list.partners);
  auto shear = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), st.list.shear);
  std::vector<double> mine;
  for (int i = 0; i < st.particles.n_owned; ++i)
    for (int k = offsets(i); k < offsets(i + 1); ++k)
      if (shear(k, 0) != 0 || shear(k, 1) != 0 || shear(k, 2) != 0)
        mine.insert(mine.end(), {double(gid(i)), double(gid(partners(k))), shear(k, 0), shear(k, 1), shear(k, 2)});
  std::vector<char> bytes;
  append_bytes(bytes, mine.data(), mine.size());
  const std::vector<char> all = sim.comm().gather(bytes);
  const double* e = reinterpret_cast<const double*>(all.data());
  for (size_t k = 0; k + 5 <= all.size() / sizeof(double); k += 5)
    s.history[{GlobalId(e[k]), GlobalId(e[k + 1])}] = {e[k + 2], e[k + 3], e[k + 4]};
}

template <class ExecSpace>
State state_of(Simulation<ExecSpace>& sim) {
  State s = by_gid(sim.to_host());
  add_history(sim, s);
  return s;
}

void expect_same(const State& a, const State& b) {
  ASSERT_EQ(a.grains.size(), b.grains.size());
  long differ = 0;
  for (const auto& [id, values] : a.grains) differ += b.grains.count(id) == 0 || b.grains.at(id) != values;
  EXPECT_EQ(differ, 0) << "grains whose x, v or omega differ in some bit";
  EXPECT_EQ(a.history.size(), b.history.size());
  long history_differ = 0;
  for (const auto& [pair, u] : a.history) history_differ += b.history.count(pair) == 0 || b.history.at(pair) != u;
  EXPECT_EQ(history_differ, 0) << "contacts whose u_t differs in some bit";
}

double rel(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

}  // namespace

// The LAMMPS benchmark (32 000 grains) for 100 steps: the comparison.
TYPED_TEST(MpiRanks, BenchmarkGivesTheSamePositionsAndEnergiesOnEveryRankCount) {
  const Comm comm = world();
  const Scene scene = bench_scene();
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  Simulation<TypeParam> sim(scene, initial, TypeParam(), comm);
  EXPECT_EQ(sim.decomposition().n_ranks(), comm.size());
  sim.run(100);
  const ThermoRow row = sim.thermo();
  const State many = state_of(sim);
  const long remote = comm.sum(static_cast<long>(sim.state().halo.counts().ghosts_remote));
  if (comm.size() > 1) EXPECT_GT(remote, 1000) << "ghosts from other ranks";
  if (!comm.is_root()) return;
  Simulation<TypeParam> one(scene, initial);
  one.run(100);
  const ThermoRow ref = one.thermo();
  expect_same(many, state_of(one));
  EXPECT_LT(rel(row.ke_trans, ref.ke_trans), 1e-12);
  EXPECT_LT(rel(row.ke_rot, ref.ke_rot), 1e-12);
  EXPECT_EQ(row.contacts, ref.contacts);
  EXPECT_EQ(row.moving, ref.moving);
  EXPECT_EQ(sim.neighbor_builds(), one.neighbor_builds());
}

// 1000 steps of the flowing benchmark: grains cross block faces at many rebuilds while they
// keep sticking contacts. Lost or misrouted history would change u_t and then the positions.
TYPED_TEST(MpiRanks, ContactHistorySurvivesMigration) {
  const Comm comm = world();
  const Scene scene = bench_scene();
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  Simulation<TypeParam> sim(scene, initial, TypeParam(), comm);
  long migrated = 0;
  for (int k = 0; k < 10; ++k) {
    sim.run(100);
    migrated += comm.sum(sim.state().halo.counts().migrated);  // at the last rebuild of each 100 steps
  }
  const State many = state_of(sim);
  if (comm.size() > 1) EXPECT_GT(migrated, 10) << "grains that changed rank";
  if (!comm.is_root()) return;
  Simulation<TypeParam> one(scene, initial);
  one.run(1000);
  const State ref = state_of(one);
  EXPECT_GT(ref.history.size(), 10000u) << "sticking contacts";
  expect_same(many, ref);
}

// A checkpoint written by all ranks continues on one rank (the root, without MPI) exactly as
// the all-rank run goes on; tests/test_mpi_runs.sh does 4 ranks -> 2 ranks with `bagnold run`.
TYPED_TEST(MpiRanks, CheckpointContinuesOnAnotherRankCount) {
  const Comm comm = world();
  const Scene scene = bench_scene();
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  Simulation<TypeParam> sim(scene, initial, TypeParam(), comm);
  sim.run(150);
  CheckpointWriter w;
  sim.write_checkpoint(w);
  const std::string path = testing::TempDir() + "/bagnold-mpi-" + std::to_string(comm.size()) + ".bin";
  w.commit(path, comm);
  sim.run(150);
  const State many = state_of(sim);
  if (!comm.is_root()) return;
  const CheckpointReader r(path);
  Simulation<TypeParam> one(scene, Simulation<TypeParam>::particles_in_checkpoint(r));
  one.read_checkpoint(r);
  EXPECT_EQ(one.step_count(), 150);
  one.run(150);
  expect_same(many, state_of(one));
  std::remove(path.c_str());
}

// The half list (the default on host backends) on many ranks against one rank: the order of the
// sums differs, so the trajectories agree to rounding amplified by 300 steps of chaotic flow
// (x, v and omega within 3e-11 measured on 2 and 4 ranks); lost or misrouted history at
// migration would be orders larger.
// Each rank holding only its part of the starting state (its share of a data file, of a built
// pile, of a checkpoint's rows) starts the same run as every rank holding all of it (reference:
// the Whole start, bit for bit with the full list), and no rank's part is more than its share.
TYPED_TEST(MpiRanks, PartsOfTheStartingStateStartTheSameRun) {
  const Comm comm = world();
  Scene scene = bench_scene();
  scene.particles.position_jitter = 0.01;  // (the parts skip the draws of the parts below)
  const HostParticles all = read_lammps_data(scene.particles.lammps_data);
  const long n = static_cast<long>(all.size());
  const long first = n * comm.rank() / comm.size(), count = n * (comm.rank() + 1) / comm.size() - first;
  const HostParticles part = read_lammps_data(scene.particles.lammps_data, first, count);
  EXPECT_EQ(static_cast<long>(part.size()), count);
  Simulation<TypeParam> whole(scene, all, TypeParam(), comm);
  Simulation<TypeParam> parted(scene, part, TypeParam(), comm, StartingShare::Part);
  EXPECT_EQ(parted.total_grains(), n);
  whole.run(60), parted.run(60);
  expect_same(state_of(whole), state_of(parted));

  // a checkpoint of the parted run, restarted from each rank's slice of its rows
  CheckpointWriter w;
  parted.write_checkpoint(w);
  const std::string path = testing::TempDir() + "/bagnold-parts-" + std::to_string(comm.size()) + ".bin";
  w.commit(path, comm);
  const CheckpointReader r(path);
  const CheckpointRows rows = CheckpointRows::slice(r, comm);
  EXPECT_LE(static_cast<long>(rows.size()), n / comm.size() + 1);
  EXPECT_EQ(comm.sum(static_cast<long>(rows.size())), n);
  Scene again = scene;
  again.particles.position_jitter = 0;  // (a restart's positions are the run's own, as `bagnold run` has it)
  Simulation<TypeParam> resumed(again, rows.particles(r.get_value<Box>("sim.box"), path), TypeParam(), comm,
                                StartingShare::PartByGid);
  resumed.read_checkpoint(r, rows);
  whole.run(60), resumed.run(60);
  expect_same(state_of(whole), state_of(resumed));
  comm.barrier();
  if (comm.is_root()) std::remove(path.c_str());

  // a built scene (lattice base, jittered pile): every rank its share of the pile, the root the base
  Scene built = load_scene(std::string(BAGNOLD_SOURCE_DIR) + "/inputs/L2-quick.toml");
  built.run.neighbor_list = NeighborListKind::Full;
  built.particles.position_jitter = 0.01;
  built.pile.velocity_spread = 0.1;
  const InitialState one = build_initial_state<TypeParam>(built, Comm::self());
  const InitialState mine = build_initial_state<TypeParam>(built, comm);
  EXPECT_EQ(comm.sum(static_cast<long>(mine.particles.size())), static_cast<long>(one.particles.size()));
  EXPECT_EQ(mine.base.top, one.base.top);
  EXPECT_EQ(mine.particles.box.hi[2], one.particles.box.hi[2]);
  Simulation<TypeParam> from_one(built, one.particles, TypeParam(), comm);
  Simulation<TypeParam> from_parts(built, mine.particles, TypeParam(), comm, mine.share);
  from_one.run(60), from_parts.run(60);
  expect_same(state_of(from_one), state_of(from_parts));
}

TYPED_TEST(MpiRanks, HalfListAgreesWithOneRankToRounding) {
  const Comm comm = world();
  const Scene scene = bench_scene(NeighborListKind::Half);
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  Simulation<TypeParam> sim(scene, initial, TypeParam(), comm);
  EXPECT_TRUE(sim.state().list.half);
  long migrated = 0;
  for (int k = 0; k < 3; ++k) {
    sim.run(100);
    migrated += comm.sum(sim.state().halo.counts().migrated);
  }
  const ThermoRow row = sim.thermo();
  const State many = state_of(sim);
  if (comm.size() > 1) EXPECT_GT(migrated, 0) << "grains that changed rank";
  if (!comm.is_root()) return;
  Simulation<TypeParam> one(scene, initial);
  one.run(300);
  const ThermoRow ref = one.thermo();
  const State single = state_of(one);
  ASSERT_EQ(many.grains.size(), single.grains.size());
  double dx = 0;
  for (const auto& [id, values] : single.grains)
    for (int d = 0; d < 9; ++d) dx = std::max(dx, std::abs(many.grains.at(id)[d] - values[d]));
  std::cout << "  half list, " << comm.size() << " ranks vs 1: max difference in x, v, omega = " << dx << "\n";
  EXPECT_LT(dx, 1e-9);
  EXPECT_LT(rel(row.ke_trans, ref.ke_trans), 1e-9);
  EXPECT_LT(rel(row.ke_rot, ref.ke_rot), 1e-9);
  EXPECT_EQ(row.contacts, ref.contacts);
}

// A decomposition that does not fit is refused before anything runs, naming the key.
TYPED_TEST(MpiRanks, DecompositionErrorsNameTheKey) {
  const Comm comm = world();
  Scene scene = bench_scene();
  const HostParticles initial = read_lammps_data(scene.particles.lammps_data);
  scene.run.decomposition = {comm.size() + 1, 1};
  try {
    Simulation<TypeParam> sim(scene, initial, TypeParam(), comm);
    ADD_FAILURE() << "a decomposition into more blocks than ranks ran";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("run.decomposition"), std::string::npos) << e.what();
  }
}

// The automatic split sends the fewest ghost grains between ranks and keeps every block at
// least one cutoff wide (counted by hand for these boxes).
TEST(Decomposition, ChosenFromTheBoxShape) {
  Scene scene = bench_scene();
  Box box;
  box.hi[0] = 40, box.hi[1] = 20;
  EXPECT_EQ(choose_decomposition(scene, box, 1, 1.1), (std::array<int, 2>{1, 1}));
  EXPECT_EQ(choose_decomposition(scene, box, 2, 1.1), (std::array<int, 2>{2, 1}));  // cut across the long side
  EXPECT_EQ(choose_decomposition(scene, box, 4, 1.1),
            (std::array<int, 2>{4, 1}));  // 20 per block < 2 x 20 / 2 + 40 / 2
  box.hi[1] = 40;
  EXPECT_EQ(choose_decomposition(scene, box, 4, 1.1),
            (std::array<int, 2>{1, 4}));  // a tie with 2 x 2: the first, fewer messages
  EXPECT_EQ(choose_decomposition(scene, box, 64, 1.1), (std::array<int, 2>{8, 8}));
  EXPECT_EQ(choose_decomposition(scene, box, 40, 1.1),
            (std::array<int, 2>{5, 8}));  // 8 + 5 per block beats 10 + 4; a tie goes to the first
  EXPECT_THROW(choose_decomposition(scene, box, 2000, 1.1), SceneError);  // blocks under a cutoff wide
  box.hi[0] = 80, box.hi[1] = 80;
  EXPECT_EQ(choose_decomposition(scene, box, 16, 1.1), (std::array<int, 2>{4, 4}));  // 20 + 20 beats 10 + 40 and 80
  box.hi[0] = 40, box.hi[1] = 40;
  scene.run.decomposition = {3, 1};
  EXPECT_THROW(choose_decomposition(scene, box, 4, 1.1), SceneError);
  scene.run.decomposition = {40, 1};
  EXPECT_THROW(choose_decomposition(scene, box, 40, 1.1), SceneError);  // 1 d wide blocks
  scene.dimension = 2;
  scene.run.decomposition.clear();
  EXPECT_EQ(choose_decomposition(scene, box, 4, 1.1), (std::array<int, 2>{4, 1}));
}

// Comm's gather and broadcast in small messages against the whole concatenation built on every rank
// (reference: each rank's bytes are known everywhere): chunks of 1, 7 and 4096 bytes, ranks of
// unequal and empty shares, so that every message boundary falls inside, at and past a share.
TEST(MpiMessages, GatherAndBroadcastInChunksKeepEveryByte) {
  const Comm comm = world();
  auto share_of = [](int r) {
    std::vector<char> b(static_cast<size_t>(r == 1 ? 0 : 13 * r + 5));
    for (size_t i = 0; i < b.size(); ++i) b[i] = static_cast<char>((31 * r + 7 * i) & 0x7f);
    return b;
  };
  std::vector<char> whole;
  for (int r = 0; r < comm.size(); ++r) {
    const std::vector<char> b = share_of(r);
    whole.insert(whole.end(), b.begin(), b.end());
  }
  for (size_t chunk : {size_t(1), size_t(7), size_t(4096)}) {
    const std::vector<char> all = gather_in_chunks(comm, share_of(comm.rank()), chunk);
    if (comm.is_root())
      EXPECT_EQ(all, whole) << "chunk " << chunk;
    else
      EXPECT_TRUE(all.empty());
    std::vector<char> sent = comm.is_root() ? whole : std::vector<char>();
    broadcast_in_chunks(comm, sent, 0, chunk);
    EXPECT_EQ(sent, whole) << "chunk " << chunk;
  }
}

// Comm::all_to_all's path past int counts, in small messages, against the bytes every rank can
// make for every pair (reference): chunks of 1, 7 and 4096 bytes, empty and unequal messages.
TEST(MpiMessages, AllToAllInChunksKeepsEveryByte) {
  const Comm comm = world();
  auto bytes = [](int from, int to) {
    std::vector<char> b(static_cast<size_t>((from + 2 * to) % 3 == 0 ? 0 : 11 * from + 17 * to + 3));
    for (size_t i = 0; i < b.size(); ++i) b[i] = static_cast<char>((13 * from + 29 * to + 5 * i) & 0x7f);
    return b;
  };
  std::vector<std::vector<char>> out(comm.size());
  for (int to = 0; to < comm.size(); ++to) out[to] = bytes(comm.rank(), to);
  for (size_t chunk : {size_t(1), size_t(7), size_t(4096)}) {
    const std::vector<std::vector<char>> in =
        comm.uses_mpi() ? all_to_all_in_chunks(comm, out, chunk) : comm.all_to_all(out);
    ASSERT_EQ(static_cast<int>(in.size()), comm.size());
    for (int from = 0; from < comm.size(); ++from) EXPECT_EQ(in[from], bytes(from, comm.rank())) << "chunk " << chunk;
  }
  const std::vector<std::vector<char>> in = comm.all_to_all(out);
  for (int from = 0; from < comm.size(); ++from) EXPECT_EQ(in[from], bytes(from, comm.rank()));
}

}  // namespace bagnold::test
