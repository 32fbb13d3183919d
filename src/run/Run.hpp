#pragma once
// One `bagnold run` on one execution space: set-up (a new state or a checkpoint's), the step loop
// with its outputs when due, and the summary. Every rank runs it; only the root writes files.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "analysis/FlowRegime.hpp"
#include "engine/BuildInitialState.hpp"
#include "engine/ProfileSampler.hpp"
#include "engine/Simulation.hpp"
#include "io/Checkpoint.hpp"
#include "io/RunFile.hpp"
#include "run/Driver.hpp"
#include "run/OutputSchedule.hpp"
#include "run/TiltSchedule.hpp"

namespace bagnold {

class Summary;

// thermo.csv, row by row as the run goes: each row is flushed as it is written, so that a reader
// (`tail -f`, a live plot) sees whole rows. A restart rewrites the rows it continues from first,
// atomically.
class ThermoFile {
 public:
  ThermoFile(const std::string& path, const std::vector<std::string>& rows_so_far);
  ~ThermoFile();
  ThermoFile(const ThermoFile&) = delete;
  ThermoFile& operator=(const ThermoFile&) = delete;
  void add(const std::string& row);

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
};

// What the run carries besides the Simulation, its samplers and monitors. Checkpointed: the
// fields are listed once, for writing and for reading (io/Checkpoint.hpp). (The box, before
// them, is the Simulation's.)
struct RunProgress {
  double floor = 0;  // the base's top: heights are measured from it
  std::string base_kind;
  BaseNumbers base;
  long done = 0;              // steps done
  double stop_at = INFINITY;  // the time at which the run ends on its own (stop_when + sample_time)
  bool settled = false;       // stop_when reached: the steady-state sampling has started
  std::string ended = "run.steps reached";
  std::vector<std::string> thermo_lines;  // a restart rewrites thermo.csv whole
  ThermoRow row;                          // the last thermo row

  template <class Archive>
  void fields(Archive& a) {
    a("driver.floor", floor);
    a("driver.base_kind", base_kind);
    a("driver.base", base);
    a("driver.done", done);
    a("driver.stop_at", stop_at);
    a("driver.settled", settled);
    a("driver.ended", ended);
    a("driver.thermo_lines", thermo_lines);
    a("driver.row", row);
  }
};

// P: the run's precision (on_precision in src/engine/Simulation.hpp picks the instance).
template <class ExecSpace, Precision P = Precision::Double>
class Run {
 public:
  using memory_space = typename ExecSpace::memory_space;

  // Validates the scene against its grains and throws SceneError before anything is written.
  Run(const Scene& scene, const RunOptions& options, const char* backend);
  ~Run();
  // The step loop and the outputs; returns the process exit code (128 + signal when stopped).
  int execute();

 private:
  // set-up
  InitialState starting_state();
  void prepare_output_folder();
  void describe_run();
  void make_profile_sampler();
  void start_fresh();
  void resume();
  void print_banner() const;
  // the loop's parts
  DueOutputs step(long k);
  void sample_profiles();
  void write_thermo_row();
  bool flow_reached() const;
  void start_sampling();
  void write_dump(long k) const;
  void write_snapshot();
  void write_run_file(const Snapshot* snapshot);
  void write_checkpoint(const char* name = "checkpoint.bin");
  void show_progress(long k, bool last);
  void print_estimate(long k);
  int stop_on_signal(int signal, long k);
  bool checkpoint_clock_due() const;
  void finish();
  // what the rows, files and summary say
  void record(const ThermoRow& row);
  void add_csv_line(const std::string& line);
  Snapshot snapshot() const;
  Summary summary(double wall) const;
  void add_halo(Summary& s) const;
  void add_neighbors_and_memory(Summary& s) const;
  void add_flow_state(Summary& s) const;

  const Scene& scene_;
  const RunOptions& options_;
  const char* backend_;
  const Comm& comm_;
  const bool root_;
  std::unique_ptr<CheckpointReader> restart_;  // --restart: the same run continues
  std::unique_ptr<CheckpointReader> warm_;     // particles.warm_start: a new run from another's state
  InitialState initial_;
  Scene first_;  // the scene at its starting angle (a tilt history's first segment)
  std::unique_ptr<Simulation<ExecSpace, P>> sim_;
  std::filesystem::path out_;
  std::string resolved_toml_;
  std::string decomposition_;
  RunInfo info_;
  RunProgress progress_;
  OutputSchedule schedule_;
  RegimeMonitor monitor_;
  TiltSchedule tilt_;
  std::unique_ptr<ProfileSampler<ExecSpace>> sampler_;
  ProfileMeta meta_;
  std::vector<ProfileWindow> windows_;
  TimeSeries series_;
  MsdReference msd_;
  double length_y_ = 0;  // the periodic width in y that displacements unwrap with (0 in 2D)
  std::unique_ptr<RunFile> run_file_;
  std::unique_ptr<ThermoFile> thermo_;
  long first_step_ = 1;
  double max_overlap_ = 0;
  long overlap_warnings_ = 0;
  bool live_ = false;  // the one-line progress display
  bool estimate_printed_ = false;
  double wall_start_ = 0, last_display_ = 0, last_checkpoint_ = 0;
};

}  // namespace bagnold
