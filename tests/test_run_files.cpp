// run.h5 and checkpoint files read back exactly what was written (host-only):
//  - a synthetic run written by RunFile reads back through the HDF5 layer value for value, in
//    the layout docs/output-format.md gives, with its snapshots kept across rewrites and the XDMF
//    sidecar naming each one; h5dump (when installed) accepts the file;
//  - a checkpoint's records round-trip bit for bit; a truncated or foreign file is refused;
//  - final.dump has a radius column and reads back value for value;
//  - the backend pick counts a run's grains as its full read would (reference: read_lammps_data
//    and the checkpoint's records), and takes Serial exactly where run/BackendChoice.hpp says.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "io/Checkpoint.hpp"
#include "io/Hdf5.hpp"
#include "scene/InitialState.hpp"
#include "io/RunFile.hpp"
#include "commands/LammpsCompare.hpp"
#include "io/LammpsData.hpp"
#include "run/BackendChoice.hpp"
#include "scene/Scene.hpp"

namespace bagnold::test {

namespace {
std::filesystem::path fresh_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("bagnold-" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

ProfileWindow synthetic_window(int n, double offset) {
  ProfileWindow w;
  w.t_start = 1.5 + offset, w.t_end = 2.5 + offset, w.theta = 23.5, w.samples = 7, w.has_stress = true;
  for (auto* v : {&w.z, &w.phi, &w.rho, &w.number, &w.vx, &w.vy, &w.vz, &w.shear_rate, &w.T_x, &w.T_y, &w.T_z, &w.T,
                  &w.coordination})
    for (int b = 0; b < n; ++b) v->push_back(offset + 0.1 * b + 0.001 * v->size());
  for (auto* v : {&w.stress_contact, &w.stress_kinetic, &w.stress})
    for (int k = 0; k < 9 * n; ++k) v->push_back(offset + k * 1e-3);
  return w;
}
}  // namespace

TEST(RunFiles, Hdf5ReadsBackWhatWasWritten) {
  const auto dir = fresh_dir("runfile");
  RunFile file(dir.string());
  RunInfo info;
  info.name = "synthetic";
  info.resolved_toml = "name = \"synthetic\"\n";
  info.dimension = 3, info.area = 200, info.base_top = 0.61, info.pile_H = 40, info.moving_grains = 8000;
  TimeSeries series;
  for (int k = 0; k < 5; ++k)
    for (auto* c : series.columns()) c->push_back(k * 1.25 + c->size() * 0.0);
  series.msd_t0 = 3.0;
  ProfileMeta meta;
  meta.grid.n_bins = 4, meta.grid.bin_width = 0.5, meta.grid.z_lo = -1.0;
  meta.sample_every = 100, meta.window = 10, meta.stress = true;
  std::vector<ProfileWindow> windows = {synthetic_window(4, 0.0)};
  Snapshot snap;
  snap.step = 1000, snap.time = 0.1;
  for (int i = 0; i < 3; ++i) {
    snap.id.push_back(10 + i), snap.type.push_back(1), snap.radius.push_back(0.5);
    for (int d = 0; d < 3; ++d) snap.x.push_back(i + 0.1 * d), snap.v.push_back(-i), snap.omega.push_back(d);
  }
  file.write(info, series, &meta, windows, &snap);
  windows.push_back(synthetic_window(4, 10.0));
  snap.step = 2000;
  file.write(info, series, &meta, windows, &snap);  // a second window and snapshot: the first snapshot stays
  EXPECT_FALSE(std::filesystem::exists(dir / "run.h5.tmp"));

  h5::Handle f = h5::open_file((dir / "run.h5").string(), false);
  EXPECT_EQ(h5::read_attr_string(f, "format"), "bagnold-run");
  h5::Handle scene = h5::open_group(f, "scene");
  EXPECT_EQ(h5::read_string(scene, "resolved_toml"), info.resolved_toml);
  EXPECT_EQ(h5::read_attr_double(scene, "base_top"), 0.61);
  EXPECT_EQ(h5::read_attr_long(scene, "moving_grains"), 8000);
  h5::Handle ts = h5::open_group(f, "timeseries");
  EXPECT_EQ(h5::read_doubles(ts, "time").data, series.time);
  EXPECT_EQ(h5::read_attr_double(ts, "msd_t0"), 3.0);
  h5::Handle pg = h5::open_group(f, "profiles");
  EXPECT_EQ(h5::children(pg), (std::vector<std::string>{"window_0000", "window_0001", "z"}));
  const h5::Doubles z = h5::read_doubles(pg, "z");
  EXPECT_EQ(z.data, (std::vector<double>{-0.75, -0.25, 0.25, 0.75}));
  h5::Handle w1 = h5::open_group(pg, "window_0001");
  EXPECT_EQ(h5::read_attr_double(w1, "t_start"), 11.5);
  EXPECT_EQ(h5::read_doubles(w1, "phi").data, windows[1].phi);
  const h5::Doubles stress = h5::read_doubles(w1, "stress");
  EXPECT_EQ(stress.shape, (std::vector<hsize_t>{4, 3, 3}));
  EXPECT_EQ(stress.data, windows[1].stress);
  h5::Handle snaps = h5::open_group(f, "snapshots");
  EXPECT_EQ(h5::children(snaps), (std::vector<std::string>{"step_0000001000", "step_0000002000"}));
  h5::Handle s1 = h5::open_group(snaps, "step_0000001000");
  EXPECT_EQ(h5::read_doubles(s1, "x").data, snap.x);
  EXPECT_EQ(h5::read_int64(s1, "id"), snap.id);

  std::ifstream xmf(dir / "run.xmf");
  std::stringstream text;
  text << xmf.rdbuf();
  EXPECT_NE(text.str().find("snapshots/step_0000002000.h5:/x"), std::string::npos);
  // each snapshot in its own file, which run.h5 links
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "snapshots" / "step_0000001000.h5"));
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "snapshots" / "step_0000002000.h5"));
  EXPECT_NE(text.str().find("Polyvertex"), std::string::npos);

  file.drop_snapshots_after(1500);  // a restart from step 1500
  h5::Handle g = h5::open_file((dir / "run.h5").string(), false);
  EXPECT_EQ(h5::children(h5::open_group(g, "snapshots")), (std::vector<std::string>{"step_0000001000"}));
  EXPECT_FALSE(std::filesystem::exists(dir / "snapshots" / "step_0000002000.h5"));

  if (std::system("command -v h5dump > /dev/null 2>&1") == 0) {
    const std::string cmd = "h5dump " + (dir / "run.h5").string() + " > /dev/null 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << "h5dump rejects run.h5";
  }
  std::filesystem::remove_all(dir);
}

// A snapshot costs its own bytes: each is a file of its own, and run.h5, rewritten at every
// snapshot, holds only links to them, so the bytes written grow linearly with the snapshot count
// (they grew with its square when run.h5 carried every snapshot).
TEST(RunFiles, SnapshotsCostTheirOwnBytes) {
  const auto dir = fresh_dir("snapshot-bytes");
  RunFile file(dir.string());
  RunInfo info;
  info.name = "synthetic";
  info.resolved_toml = "name = \"synthetic\"\n";
  TimeSeries series;
  series.step = {0}, series.time = {0}, series.ke_trans = {1}, series.ke_rot = {0}, series.contacts = {0};
  series.coordination = {0}, series.theta = {24}, series.height = {1}, series.msd_y = {0}, series.msd_z = {0};
  Snapshot snap;
  for (int i = 0; i < 2000; ++i) {
    snap.id.push_back(i), snap.type.push_back(1), snap.radius.push_back(0.5);
    for (int d = 0; d < 3; ++d) snap.x.push_back(i + d), snap.v.push_back(d), snap.omega.push_back(-d);
  }
  std::vector<std::uintmax_t> run_h5;  // run.h5's size after each snapshot: what each rewrite writes of it
  std::uintmax_t snapshot_bytes = 0;
  for (int k = 1; k <= 20; ++k) {
    snap.step = 1000 * k, snap.time = 0.1 * k;
    file.write(info, series, nullptr, {}, &snap);
    run_h5.push_back(std::filesystem::file_size(dir / "run.h5"));
    char name[48];
    std::snprintf(name, sizeof name, "step_%010d.h5", 1000 * k);
    snapshot_bytes = std::filesystem::file_size(dir / "snapshots" / name);
  }
  EXPECT_GT(snapshot_bytes, 2000u * 8 * 10) << "a snapshot file holds its grains";
  // 19 more links add far less than one snapshot's bytes to run.h5
  EXPECT_LT(run_h5.back() - run_h5.front(), snapshot_bytes / 10) << run_h5.front() << " -> " << run_h5.back();
  h5::Handle f = h5::open_file((dir / "run.h5").string(), false);
  h5::Handle s20 = h5::open_group(h5::open_group(f, "snapshots"), "step_0000020000");
  EXPECT_EQ(h5::read_doubles(s20, "x").data, snap.x) << "read through run.h5's link";
}

TEST(RunFiles, MissingOrForeignHdf5FileIsAClearError) {
  const auto dir = fresh_dir("runfile-bad");
  std::ofstream((dir / "run.h5").string()) << "not hdf5";
  try {
    h5::open_file((dir / "run.h5").string(), false);
    FAIL() << "opened a text file as HDF5";
  } catch (const h5::Error& e) {
    EXPECT_NE(std::string(e.what()).find("run.h5"), std::string::npos);
  }
  std::filesystem::remove_all(dir);
}

TEST(RunFiles, CheckpointRecordsRoundTrip) {
  const auto dir = fresh_dir("checkpoint");
  const std::string path = (dir / "c.bin").string();
  CheckpointWriter w;
  const std::vector<double> values = {1.0, -0.0, std::nextafter(1.0, 2.0), 1e-300, std::nan("")};
  w.put("values", values);
  w.put_value("count", 42L);
  w.put_strings("lines", {"a,b\n", "", "third"});
  w.commit(path, Comm::self());
  const CheckpointReader r(path);
  const std::vector<double> back = r.get<double>("values");
  ASSERT_EQ(back.size(), values.size());
  for (size_t k = 0; k < values.size(); ++k) EXPECT_EQ(std::memcmp(&back[k], &values[k], sizeof(double)), 0);
  EXPECT_EQ(r.get_value<long>("count"), 42);
  EXPECT_EQ(r.get_strings("lines"), (std::vector<std::string>{"a,b\n", "", "third"}));
  EXPECT_THROW(r.get<double>("missing"), CheckpointError);
  // truncated: the end record is gone
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 5);
  EXPECT_THROW(CheckpointReader{path}, CheckpointError);
  std::ofstream(path) << "something else";
  EXPECT_THROW(CheckpointReader{path}, CheckpointError);
  std::filesystem::remove_all(dir);
}

// final.data (reference: the LAMMPS data format read_lammps_data accepts): every grain comes back
// with its id, type, radius, image flags, position, velocity and spin to the bit, and its mass
// from diameter and density to rounding.
TEST(RunFiles, FinalDataRoundTrips) {
  HostParticles p;
  p.box.lo[0] = 0, p.box.hi[0] = 10, p.box.lo[1] = -2, p.box.hi[1] = 3, p.box.lo[2] = -1, p.box.hi[2] = 20.5;
  p.add(7, 1, 0.5, 1.0, {1.25, -1.0 / 3.0, 4.0});
  p.v.back() = {0.1, -2.0 / 7.0, 3e-9};
  p.omega.back() = {-1.0, 0.5, 1.0 / 9.0};
  p.image.back() = {-3, 2, 0};
  p.add(2, 2, 0.5, M_PI / 6.0, {9.999, 2.5, -0.5});
  const std::string path =
      (std::filesystem::temp_directory_path() / ("bagnold-final-" + std::to_string(::getpid()) + ".data")).string();
  write_lammps_data(path, "round trip", p);
  const HostParticles q = read_lammps_data(path);
  std::filesystem::remove(path);
  ASSERT_EQ(q.size(), 2u);
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(q.box.lo[d], p.box.lo[d]);
    EXPECT_EQ(q.box.hi[d], p.box.hi[d]);
  }
  for (size_t k = 0; k < 2; ++k) {
    const size_t i = p.gid[k] == q.gid[0] ? 0 : 1;  // written sorted by id
    EXPECT_EQ(q.gid[i], p.gid[k]);
    EXPECT_EQ(q.type[i], p.type[k]);
    EXPECT_EQ(q.radius[i], p.radius[k]);
    EXPECT_NEAR(q.mass[i], p.mass[k], 1e-15 * p.mass[k]);
    EXPECT_EQ(q.x[i], p.x[k]);
    EXPECT_EQ(q.v[i], p.v[k]);
    EXPECT_EQ(q.omega[i], p.omega[k]);
    EXPECT_EQ(q.image[i], p.image[k]);
  }
  EXPECT_EQ(q.gid[0], 2);
}

// final.dump as OVITO and `bagnold compare` read it: a radius column beside LAMMPS's own, and
// every value back to the bit through the dump reader, which takes columns by name.
TEST(RunFiles, DumpCarriesRadiiAndReadsBack) {
  HostParticles p;
  p.box.lo[0] = 0, p.box.hi[0] = 10, p.box.lo[1] = 0, p.box.hi[1] = 5, p.box.lo[2] = 0, p.box.hi[2] = 20;
  p.add(3, 1, 0.5, 1.0, {1.25, -1.0 / 3.0, 4.0});
  p.v.back() = {0.1, -2.0 / 7.0, 3e-9};
  p.omega.back() = {-1.0, 0.5, 1.0 / 9.0};
  p.add(1, 2, 1.0, 8.0, {9.5, 2.5, 0.5});  // a base grain of twice the diameter
  const std::string path =
      (std::filesystem::temp_directory_path() / ("bagnold-dump-" + std::to_string(::getpid()) + ".dump")).string();
  write_lammps_dump(path, 42, p);
  std::ifstream in(path);
  std::string line, header, first;
  while (std::getline(in, line) && line.rfind("ITEM: ATOMS", 0) != 0) {
  }
  header = line;
  std::getline(in, first);
  EXPECT_EQ(header, "ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz");
  EXPECT_EQ(first.substr(0, 6), "1 2 1 ");  // sorted by id; radius 1
  const DumpFrame frame = read_lammps_dump(path);
  std::filesystem::remove(path);
  EXPECT_EQ(frame.step, 42);
  ASSERT_EQ(frame.atoms.size(), 2u);
  const auto& a = frame.atoms.at(3);
  for (int d = 0; d < 3; ++d) {
    EXPECT_EQ(a[d], p.x[0][d]);
    EXPECT_EQ(a[3 + d], p.v[0][d]);
    EXPECT_EQ(a[6 + d], p.omega[0][d]);
  }
}

// The pick's count without building: the LAMMPS data header against every atom read, a
// checkpoint's count against its grain records.
TEST(BackendChoice, CountsTheGrainsARunStartsWith) {
  const std::string source = BAGNOLD_SOURCE_DIR;
  Scene bench = load_scene(source + "/inputs/lammps-bench-chute.toml");
  EXPECT_EQ(grains_at_start(bench, ""), static_cast<long>(read_lammps_data(bench.particles.lammps_data).size()));
  Scene warm = load_scene(source + "/inputs/L3-quick.toml",
                          {"particles.warm_start=\"" + source + "/inputs/states/L3-quick-24.ckpt.gz\""});
  EXPECT_EQ(grains_at_start(warm, ""),
            static_cast<long>(CheckpointReader(warm.particles.warm_start).get<GlobalId>("grain.gid_order").size()));
}

// A preparation segment that a warm start leaves out is not held to the steady window: a warm
// start may judge over a longer window than the cold preparation waits (reference: the rule in
// check_tilt_durations, which a cold start still obeys).
TEST(WarmStarts, IgnoreTheDurationsOfSegmentsTheyLeaveOut) {
  const std::string source = BAGNOLD_SOURCE_DIR;
  const std::vector<std::string> long_window = {"steady.window=100.0"};
  EXPECT_THROW(load_scene(source + "/inputs/L2-quick.toml", long_window), SceneError);
  std::vector<std::string> warm = long_window;
  warm.push_back("particles.warm_start=\"" + source + "/inputs/states/L2-quick-22.ckpt.gz\"");
  EXPECT_NO_THROW(load_scene(source + "/inputs/L2-quick.toml", warm));
}

// A named backend is kept; one thread otherwise runs on Serial; with nothing named, Serial below
// the threshold and OpenMP from it; the count is asked for only when it decides.
TEST(BackendChoice, SerialForOneThreadOrASmallPileWhenNothingIsNamed) {
  int asked = 0;
  auto grains = [&](long n) {
    return [&asked, n] {
      ++asked;
      return n;
    };
  };
  const long small = kThreadsPayFromGrains - 1, large = kThreadsPayFromGrains;
  EXPECT_FALSE(choose_host_backend(true, false, 1, grains(small)).serial);  // --backend openmp --threads 1
  EXPECT_TRUE(choose_host_backend(true, true, 2, grains(small)).why.empty());
  EXPECT_TRUE(choose_host_backend(false, true, 1, grains(large)).serial);  // --threads 1
  EXPECT_TRUE(choose_host_backend(false, false, 1, grains(large)).serial);
  EXPECT_FALSE(choose_host_backend(false, true, 2, grains(small)).serial);  // --threads 2
  EXPECT_EQ(asked, 0);
  const BackendChoice below = choose_host_backend(false, false, 2, grains(small));
  const BackendChoice from = choose_host_backend(false, false, 2, grains(large));
  EXPECT_EQ(asked, 2);
  EXPECT_TRUE(below.serial);
  EXPECT_FALSE(from.serial);
  EXPECT_NE(below.why.find(std::to_string(small) + " grains per rank"), std::string::npos) << below.why;
  EXPECT_NE(from.why.find("OpenMP on 2 threads"), std::string::npos) << from.why;
}

}  // namespace bagnold::test
