#include "io/RunFile.hpp"

#include <algorithm>
#include <type_traits>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "base/AtomicFile.hpp"
#include "base/Comm.hpp"
#include "base/FaultPoint.hpp"
#include "base/Version.hpp"
#include "io/Hdf5.hpp"

namespace bagnold {

namespace {

std::string snapshot_name(long step) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "step_%010ld", step);
  return buf;
}

void write_profile_window(hid_t parent, const std::string& name, const ProfileWindow& w) {
  h5::Handle g = h5::create_group(parent, name);
  h5::write_attr(g, "t_start", w.t_start);
  h5::write_attr(g, "t_end", w.t_end);
  h5::write_attr(g, "samples", w.samples);
  h5::write_attr(g, "theta", w.theta);
  const std::vector<std::pair<const char*, const std::vector<double>*>> fields = {{"phi", &w.phi},
                                                                                  {"rho", &w.rho},
                                                                                  {"number", &w.number},
                                                                                  {"vx", &w.vx},
                                                                                  {"vy", &w.vy},
                                                                                  {"vz", &w.vz},
                                                                                  {"shear_rate", &w.shear_rate},
                                                                                  {"T_x", &w.T_x},
                                                                                  {"T_y", &w.T_y},
                                                                                  {"T_z", &w.T_z},
                                                                                  {"T", &w.T},
                                                                                  {"coordination", &w.coordination}};
  for (const auto& [field, values] : fields) h5::write(g, field, *values);
  const std::vector<hsize_t> tensor = {w.n_bins(), 3, 3};
  h5::write(g, "stress_kinetic", w.stress_kinetic, tensor);
  if (w.has_stress) {
    h5::write(g, "stress_contact", w.stress_contact, tensor);
    h5::write(g, "stress", w.stress, tensor);
  }
  if (w.has_dissipation) {
    h5::write(g, "dissipation_dashpots", w.dissipation_dashpots);
    h5::write(g, "dissipation_friction", w.dissipation_friction);
    h5::write(g, "dissipation_opened", w.dissipation_opened);
  }
}

}  // namespace

RunFile::RunFile(std::string dir)
    : dir_(std::move(dir)),
      h5_((std::filesystem::path(dir_) / "run.h5").string()),
      xmf_((std::filesystem::path(dir_) / "run.xmf").string()),
      snapshots_((std::filesystem::path(dir_) / "snapshots").string()) {}

void RunFile::write(const RunInfo& info, const TimeSeries& series, const ProfileMeta* profiles,
                    const std::vector<ProfileWindow>& windows, const Snapshot* snapshot) {
  if (snapshot) write_snapshot(*snapshot, Comm::self());  // its own file first: run.h5 then links it
  const std::string tmp = h5_ + ".tmp";
  {
    h5::Handle file = h5::create_file(tmp);
    h5::write_attr(file, "format", std::string("bagnold-run"));
    h5::write_attr(file, "format_version", 1L);
    h5::write_attr(file, "bagnold_version", std::string(kVersion));
    h5::write_attr(file, "bagnold_commit", std::string(kCommit));

    h5::Handle scene = h5::create_group(file, "scene");
    h5::write_string(scene, "resolved_toml", info.resolved_toml);
    h5::write_attr(scene, "name", info.name);
    h5::write_attr(scene, "dimension", static_cast<long>(info.dimension));
    h5::write_attr(scene, "g", info.g);
    h5::write_attr(scene, "area", info.area);
    h5::write_attr(scene, "grain_diameter", info.grain_diameter);
    h5::write_attr(scene, "grain_density", info.grain_density);
    h5::write_attr(scene, "base_top", info.base_top);
    h5::write_attr(scene, "moving_grains", info.moving_grains);
    h5::write_attr(scene, "pile_H", info.pile_H);
    h5::write_attr(scene, "ranks", info.ranks);
    h5::write_attr(scene, "decomposition", info.decomposition);
    h5::write_attr(scene, "precision", info.precision);

    h5::Handle ts = h5::create_group(file, "timeseries");
    TimeSeries copy = series;
    const std::vector<std::string> names = series.names();
    const auto columns = copy.columns();
    for (size_t k = 0; k < names.size(); ++k) h5::write(ts, names[k], *columns[k]);
    h5::write_attr(ts, "msd_t0", series.msd_t0);
    h5::write_attr(ts, "msd_z_lo", series.msd_z_lo);
    h5::write_attr(ts, "msd_z_hi", series.msd_z_hi);
    h5::write_attr(ts, "msd_grains", series.msd_grains);

    if (profiles) {
      h5::Handle pg = h5::create_group(file, "profiles");
      const ProfileGridShape& g = profiles->grid;
      h5::write_attr(pg, "bin_width", g.bin_width);
      h5::write_attr(pg, "z_lo", g.z_lo);
      h5::write_attr(pg, "n_bins", static_cast<long>(g.n_bins));
      h5::write_attr(pg, "method", std::string(g.gaussian ? "gaussian" : "bins"));
      h5::write_attr(pg, "gaussian_width", g.gaussian ? g.width : 0.0);
      h5::write_attr(pg, "sample_every", profiles->sample_every);
      h5::write_attr(pg, "window", profiles->window);
      h5::write_attr(pg, "stress", static_cast<long>(profiles->stress));
      std::vector<double> z(g.n_bins);
      for (int b = 0; b < g.n_bins; ++b) z[b] = g.z_lo + (b + 0.5) * g.bin_width;
      h5::write(pg, "z", z);
      for (size_t k = 0; k < windows.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "window_%04zu", k);
        write_profile_window(pg, name, windows[k]);
      }
    }

    H5Fflush(file, H5F_SCOPE_GLOBAL);
    fault_point("run.h5");  // (the output tests: a kill in mid-write)
    link_snapshots(file);
    H5Fflush(file, H5F_SCOPE_GLOBAL);
  }
  write_xmf(tmp);
  if (std::rename(tmp.c_str(), h5_.c_str()) != 0) throw h5::Error(h5_ + ": cannot rename " + tmp + " into place");
}

// Each snapshot in a file of its own, snapshots/step_N.h5 (under a temporary name until complete),
// so that a snapshot costs its own bytes: run.h5 holds only links to them. The root lays the file
// out (attributes, and every dataset's bytes reserved), then each rank writes its own rows in
// place, in rank order (MPI-IO).
void RunFile::write_snapshot(const Snapshot& mine, const Comm& comm) const {
  const std::string path = (std::filesystem::path(snapshots_) / (snapshot_name(mine.step) + ".h5")).string();
  const std::string tmp = path + ".tmp";
  const std::vector<long> counts = comm.all_gather(static_cast<long>(mine.id.size()));
  hsize_t n = 0, below = 0;
  for (int r = 0; r < comm.size(); ++r) n += counts[r], below += r < comm.rank() ? counts[r] : 0;
  // id, type, radius, x, v, omega: where each starts, and its bytes per row
  const char* names[] = {"id", "type", "radius", "x", "v", "omega"};
  const h5::Stored types[] = {h5::Stored::I64, h5::Stored::I32, h5::Stored::F64,
                              h5::Stored::F64, h5::Stored::F64, h5::Stored::F64};
  const size_t row_bytes[] = {8, 4, 8, 24, 24, 24};
  const void* rows[] = {mine.id.data(), mine.type.data(), mine.radius.data(),
                        mine.x.data(),  mine.v.data(),    mine.omega.data()};
  std::vector<char> at_bytes(6 * sizeof(std::uint64_t), 0);
  std::string error;
  if (comm.is_root()) {
    try {
      std::filesystem::create_directories(snapshots_);
      h5::Handle s = h5::create_file(tmp);
      h5::write_attr(s, "step", mine.step);
      h5::write_attr(s, "time", mine.time);
      for (int k = 0; k < 6; ++k) {
        const std::uint64_t at =
            n == 0 ? 0
                   : h5::reserve(s, names[k], types[k], k < 3 ? std::vector<hsize_t>{n} : std::vector<hsize_t>{n, 3});
        if (n == 0 && k == 0) h5::write(s, names[k], std::vector<std::int64_t>());
        if (n == 0 && k == 1) h5::write(s, names[k], std::vector<std::int32_t>());
        if (n == 0 && k > 1)
          h5::write(s, names[k], std::vector<double>(), k < 3 ? std::vector<hsize_t>{0} : std::vector<hsize_t>{0, 3});
        std::memcpy(at_bytes.data() + k * sizeof at, &at, sizeof at);
      }
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  error = comm.first_message(error);
  if (!error.empty()) {
    if (comm.is_root()) std::remove(tmp.c_str());
    throw h5::Error(error);
  }
  comm.broadcast(at_bytes);
  try {
    SharedFile f(comm, tmp, SharedFile::Keep);
    for (int k = 0; k < 6; ++k) {
      if (k == 4) fault_point("snapshot");  // (the output tests: a kill in mid-write)
      std::uint64_t at = 0;
      std::memcpy(&at, at_bytes.data() + k * sizeof at, sizeof at);
      f.write_at(at + below * row_bytes[k], rows[k], mine.id.size() * row_bytes[k]);
    }
    f.close();
  } catch (const std::exception& e) {
    error = e.what();
  }
  if (error.empty() && comm.is_root() && std::rename(tmp.c_str(), path.c_str()) != 0)
    error = path + ": cannot rename " + tmp + " into place";
  error = comm.first_message(error);
  if (!error.empty()) {
    if (comm.is_root()) std::remove(tmp.c_str());
    throw h5::Error(error);
  }
}

// The complete snapshot files, by name (= by step).
std::vector<std::string> RunFile::snapshot_names() const {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(snapshots_, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("step_", 0) == 0 && e.path().extension() == ".h5") names.push_back(e.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

// /snapshots/step_N: an external link to snapshots/step_N.h5, found beside run.h5.
void RunFile::link_snapshots(std::int64_t file) const {
  static_assert(std::is_same_v<hid_t, std::int64_t>, "an HDF5 id is a 64-bit integer");
  const std::vector<std::string> names = snapshot_names();
  if (names.empty()) return;
  h5::Handle snaps = h5::create_group(file, "snapshots");
  for (const std::string& name : names)
    if (H5Lcreate_external(("snapshots/" + name + ".h5").c_str(), "/", snaps, name.c_str(), H5P_DEFAULT, H5P_DEFAULT) <
        0)
      throw h5::Error(h5_ + ": cannot link snapshot " + name);
}

void RunFile::drop_snapshots_after(long step) {
  if (!std::filesystem::exists(h5_)) return;
  for (const std::string& name : snapshot_names())
    if (std::stol(name.substr(5)) > step) std::filesystem::remove(std::filesystem::path(snapshots_) / (name + ".h5"));
  const std::string tmp = h5_ + ".tmp";
  std::filesystem::copy_file(h5_, tmp, std::filesystem::copy_options::overwrite_existing);
  {
    h5::Handle file = h5::open_file(tmp, true);
    if (h5::exists(file, "snapshots")) h5::remove(file, "snapshots");
    link_snapshots(file);
  }
  write_xmf(tmp);
  if (std::rename(tmp.c_str(), h5_.c_str()) != 0) throw h5::Error(h5_ + ": cannot rename " + tmp + " into place");
}

// The sidecar lists the snapshot files (the ones the file about to become run.h5 links).
void RunFile::write_xmf(const std::string&) const {
  AtomicFile f(xmf_);
  std::FILE* o = f.handle();
  std::fprintf(o,
               "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n <Domain>\n");
  std::fprintf(o, "  <Grid Name=\"grains\" GridType=\"Collection\" CollectionType=\"Temporal\">\n");
  {
    for (const std::string& name : snapshot_names()) {
      h5::Handle s = h5::open_file((std::filesystem::path(snapshots_) / (name + ".h5")).string(), false);
      const long n = static_cast<long>(h5::read_int64(s, "id").size());
      const std::string at = "snapshots/" + name + ".h5:/";
      std::fprintf(o, "   <Grid Name=\"%s\" GridType=\"Uniform\">\n    <Time Value=\"%.10g\"/>\n", name.c_str(),
                   h5::read_attr_double(s, "time"));
      std::fprintf(o, "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"%ld\"/>\n", n);
      std::fprintf(o,
                   "    <Geometry GeometryType=\"XYZ\">\n     <DataItem Dimensions=\"%ld 3\" NumberType=\"Float\" "
                   "Precision=\"8\" Format=\"HDF\">%sx</DataItem>\n    </Geometry>\n",
                   n, at.c_str());
      const struct {
        const char* name;
        const char* kind;
        const char* number;
        int precision;
        int width;
      } attrs[] = {{"id", "Scalar", "Int", 8, 1},
                   {"type", "Scalar", "Int", 4, 1},
                   {"radius", "Scalar", "Float", 8, 1},
                   {"v", "Vector", "Float", 8, 3},
                   {"omega", "Vector", "Float", 8, 3}};
      for (const auto& a : attrs) {
        std::fprintf(o, "    <Attribute Name=\"%s\" AttributeType=\"%s\" Center=\"Node\">\n", a.name, a.kind);
        if (a.width == 1)
          std::fprintf(
              o,
              "     <DataItem Dimensions=\"%ld\" NumberType=\"%s\" Precision=\"%d\" Format=\"HDF\">%s%s</DataItem>\n",
              n, a.number, a.precision, at.c_str(), a.name);
        else
          std::fprintf(
              o,
              "     <DataItem Dimensions=\"%ld 3\" NumberType=\"%s\" Precision=\"%d\" Format=\"HDF\">%s%s</DataItem>\n",
              n, a.number, a.precision, at.c_str(), a.name);
        std::fprintf(o, "    </Attribute>\n");
      }
      std::fprintf(o, "   </Grid>\n");
    }
  }
  std::fprintf(o, "  </Grid>\n </Domain>\n</Xdmf>\n");
  f.commit();
}

}  // namespace bagnold
