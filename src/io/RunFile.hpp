#pragma once
// run.h5 and its XDMF sidecar run.xmf (layout: docs/output-format.md). Each snapshot is a file of
// its own, snapshots/step_N.h5, that run.h5 links, written by every rank for its own grains. Each write() makes a new
// complete run.h5 next to the old one (scene, series, profiles, links: small) and renames it into place, so an
// interrupted run never leaves a corrupt run.h5, and a snapshot costs its own bytes once.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "base/Comm.hpp"
#include "io/ProfileWindow.hpp"

namespace bagnold {

struct RunInfo {
  std::string name, resolved_toml;
  int dimension = 3;
  double g = 1, area = 1, grain_diameter = 1, grain_density = 1, base_top = 0, pile_H = 0;
  long moving_grains = 0;
  long ranks = 1;  // MPI ranks of the run, and their blocks in x and y
  std::string decomposition = "1 x 1";
  std::string precision = "double";  // run.precision: the storage of the grains' fields
};

struct TimeSeries {
  std::vector<double> step, time, ke_trans, ke_rot, contacts, coordination, theta, height, msd_y, msd_z;
  // run.energy_budget: the thermo rows' budget (engine/EnergyLedger.hpp's BudgetRow), as thermo.csv has it
  bool budget = false;
  std::vector<double> elastic, work_gravity, loss_normal_damping, loss_tangential_damping, loss_friction, loss_opened,
      source_hertz, source_turn, closure;
  double msd_t0 = std::numeric_limits<double>::quiet_NaN();
  double msd_z_lo = 0, msd_z_hi = 0;
  long msd_grains = 0;
  size_t size() const { return step.size(); }
  std::vector<std::vector<double>*> columns() {
    std::vector<std::vector<double>*> c = {&step,         &time,  &ke_trans, &ke_rot, &contacts,
                                           &coordination, &theta, &height,   &msd_y,  &msd_z};
    if (budget)
      c.insert(c.end(), {&elastic, &work_gravity, &loss_normal_damping, &loss_tangential_damping, &loss_friction,
                         &loss_opened, &source_hertz, &source_turn, &closure});
    return c;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> n = {"step",         "time",  "ke_trans", "ke_rot", "contacts",
                                  "coordination", "theta", "height",   "msd_y",  "msd_z"};
    if (budget) n.insert(n.end(), budget_names().begin(), budget_names().end());
    return n;
  }
  static const std::vector<std::string>& budget_names() {
    static const std::vector<std::string> n = {
        "elastic",       "work_gravity", "loss_normal_damping", "loss_tangential_damping",
        "loss_friction", "loss_opened",  "source_hertz",        "source_turn",
        "closure"};
    return n;
  }
  // The checkpoint's records (io/Checkpoint.hpp): one list for CheckpointSave and CheckpointLoad.
  template <class Archive>
  void fields(Archive& a) {
    const std::vector<std::string> n = names();
    const std::vector<std::vector<double>*> c = columns();
    for (size_t k = 0; k < n.size(); ++k) a("series." + n[k], *c[k]);
    std::vector<double> msd = {msd_t0, msd_z_lo, msd_z_hi, double(msd_grains)};  // one record of four
    a("series.msd", msd);
    msd_t0 = msd.at(0), msd_z_lo = msd.at(1), msd_z_hi = msd.at(2), msd_grains = static_cast<long>(msd.at(3));
  }
};

struct ProfileMeta {
  ProfileGridShape grid;
  long sample_every = 0;
  double window = 0;
  bool stress = false;
};

struct Snapshot {
  long step = 0;
  double time = 0;
  std::vector<std::int64_t> id;
  std::vector<std::int32_t> type;
  std::vector<double> radius, x, v, omega;  // x, v, omega: n x 3
};

class RunFile {
 public:
  explicit RunFile(std::string dir);
  // profiles may be null (no [profiles]); snapshot, when given, is added to those already there
  // (one process's; with several ranks, write_snapshot first, then this on the root).
  void write(const RunInfo& info, const TimeSeries& series, const ProfileMeta* profiles,
             const std::vector<ProfileWindow>& windows, const Snapshot* snapshot);
  // snapshots/step_N.h5 from every rank's grains (collective: `mine` is this rank's); the next
  // write() links it.
  void write_snapshot(const Snapshot& mine, const Comm& comm) const;
  // A restart from step `step`: forget snapshots taken after it (the run will take them again).
  void drop_snapshots_after(long step);
  std::string h5_path() const { return h5_; }

 private:
  void write_xmf(const std::string& h5_tmp) const;
  std::vector<std::string> snapshot_names() const;
  void link_snapshots(std::int64_t file) const;  // (an HDF5 file id)
  std::string dir_, h5_, xmf_, snapshots_;
};

}  // namespace bagnold
