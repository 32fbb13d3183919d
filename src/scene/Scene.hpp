#pragma once
// A scene: one TOML file parsed once into this typed, validated configuration (reduced units:
// lengths in d, times in sqrt(d/g), masses in m). Every mistake is a SceneError naming the file,
// the line and the key.
#include <cmath>
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/Effects.hpp"

namespace bagnold {

struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// run.precision = "mixed" or "float" in a build without them (kernels/Precision.hpp)
inline constexpr const char* kPrecisionNotBuilt =
    "run.precision \"mixed\" and \"float\" are compiled only with the CMake option BAGNOLD_ALL_PRECISIONS=ON "
    "(scripts/setup.sh --tests turns it on; this build has double alone)";

enum class ContactModel { L, H };  // Silbert's Model L (linear) and Model H (Hertz)

struct ContactSettings {
  ContactModel model = ContactModel::L;
  double kn = 2e5;
  double gamma_n = 50.0;
  double kt_over_kn = 2.0 / 7.0;
  double gamma_t_over_gamma_n = 0.0;
  double mu = 0.5;
  // Given instead of gamma_n: the normal restitution coefficient of two moving grains of the
  // lightest mass (Model L's e_n = exp(-gamma_n t_col / 2)), so that k_n can change at fixed e_n.
  // NaN: gamma_n is given. Scene::resolve_for_grains turns it into gamma_n.
  double restitution = std::nan("");
  bool rotation = true;
  LeverArm lever_arm = LeverArm::HalfDistance;
  HistoryUpdate history_update = HistoryUpdate::Paper;
  bool truncate_history = true;
  double kt() const { return kt_over_kn * kn; }
  double gamma_t() const { return gamma_t_over_gamma_n * gamma_n; }
  bool friction() const { return mu > 0 && kt() > 0; }
  bool tangential_damping() const { return mu > 0 && gamma_t() > 0; }
  // Spins are integrated only when something can apply a torque.
  bool spins() const { return rotation && (friction() || tangential_damping()); }
};

struct ParticleSettings {
  std::string lammps_data;            // resolved path; empty: the scene builds its own base and pile
  std::vector<int> frozen_types;      // LAMMPS types that form the frozen base
  double max_initial_overlap = 0.05;  // of the smaller diameter
  double position_jitter = 0.0;       // uniform random shift of moving particles, in d
  std::uint64_t seed = 1;
  // a warm start: another run's checkpoint (a file, plain or .gz, or a run folder's checkpoint.bin)
  // whose grains, velocities and contact history replace the built or read starting state
  std::string warm_start;
};

// The frozen rough bottom of a built scene (no LAMMPS data file).
enum class BaseKind {
  RandomPacking,        // 3D: a slice of a settled random packing (the paper's 3D base)
  Row,                  // a regular row (2D) or square lattice (3D) of touching spheres: the paper's 2D base
  DisorderedMonolayer,  // one layer of spheres at random, non-overlapping positions in the plane
  FlatWall              // no grains: a flat frictional wall at z = 0
};

struct BaseSettings {
  BaseKind kind = BaseKind::RandomPacking;
  double diameter = 1.0;       // of the base grains (the paper: d in 3D, 2d in 2D)
  double thickness = 1.2;      // random packing: the slice's thickness, centre to centre, in d
  double coverage = 0.5;       // disordered monolayer: projected area (3D) or length (2D) fraction
  long settle_steps = 400000;  // random packing: the most steps its settling run may take
};

enum class PileLattice { SimpleCubic, Triangular };

// The initial pile of a built scene: a lattice above the base, H = N d^2 / A (3D) or N d / L (2D).
struct PileSettings {
  double length = 20.0;   // L_x, in d
  double width = 10.0;    // L_y (3D only), in d
  double height = 0.0;    // H; or
  long grains = 0;        // N (exactly one of the two is given)
  double diameter = 1.0;  // of the flowing grains; their mass is 1 when the diameter is 1
  PileLattice lattice = PileLattice::SimpleCubic;
  double spacing = 1.02;            // smallest lattice spacing, in grain diameters
  double occupancy = 0.8;           // simple cubic: fraction of lattice sites filled at random
  double velocity_spread = 0.0;     // standard deviation of each random initial velocity component
  long count(int dimension) const;  // N, from height when grains is 0
};

enum class Integrator { Verlet, Gear };  // velocity-Verlet (LAMMPS) or third-order Gear predictor-corrector (the paper)
// Which rows hold a pair of moving grains (kernels/NeighborList.hpp). Auto: half on host
// backends (each pair's arithmetic done once), full on CUDA (no write conflicts between threads).
enum class NeighborListKind { Auto, Half, Full };
// When a neighbor list is rebuilt (kernels/SkinFrame.hpp). Displacement: LAMMPS's check, once a
// grain has moved half the skin. MeanFlow: the same bound on displacements measured from a mean
// shear flow fitted at each build, where that predicts longer intervals; never misses a contact.
enum class SkinCheck { MeanFlow, Displacement };

struct RunSettings {
  double dt = 1e-4;
  // Given instead of dt: dt = t_col / steps_per_collision for the lightest moving grains
  // (Scene::resolve_for_grains); 0: dt is given.
  double steps_per_collision = 0;
  Integrator integrator = Integrator::Verlet;
  Precision precision = Precision::Double;
  // MPI ranks in x and y ([] = chosen from the box shape); their product must be the rank count
  std::vector<int> decomposition;
  NeighborListKind neighbor_list = NeighborListKind::Auto;
  long rebuild_every = 0;  // 0: rebuild when the skin check says so (skin_check); N: every N steps, unchecked
  SkinCheck skin_check = SkinCheck::MeanFlow;
  double overlap_warning = 0.05;  // warn when a contact overlaps by more than this fraction of the smaller diameter
  long steps = 1000;
  double skin = 0.1;
  long thermo_every = 100;
  double inertia_factor =
      0.4;  // I = factor m R^2: 2/5 for spheres (the paper's projected spheres in 2D), 1/2 for discs
  // Book every contact's energy terms each step (kernels/EnergyBudget.hpp): thermo.csv's budget
  // columns and the dissipation profiles. Off: the force kernels carry none of it.
  bool energy_budget = false;
};

// One segment of the tilt history theta(t).
struct TiltSegment {
  enum class Kind { Hold, Ramp, Scan } kind = Kind::Hold;
  double theta = 0;            // hold: the angle (default gravity.theta); ramp: the target; scan: the start
  double from = std::nan("");  // ramp: the starting angle (NaN: wherever theta stands)
  double duration = 0;         // hold: how long (or the longest wait with `until`); ramp: how long
  double rate = 0;             // ramp: degrees per time unit, instead of a duration
  enum class Until { Time, Steady, Stopped, Flowing, Settled } until = Until::Time;
  // scan: lower theta by `step` every `duration` until the pile stops (theta_stop), then raise it
  // by `step` every `duration` until it flows again (theta_flow); theta bounds the scan.
  double step = 0.5;
  double lowest = 0, highest = 90;
  long line = 0;  // where the segment stood in the scene file
  // preparation of a built state (a lattice disordered at 30 degrees): left out of a warm start,
  // which begins from a state already prepared
  bool cold_start_only = false;
};

// Steady-state and regime detection from the kinetic-energy time series (docs/regimes.md).
struct SteadySettings {
  double window = 50.0;       // time units of the judgement window
  int blocks = 10;            // blocks of the window whose means the trend is fitted through
  double significance = 3.0;  // a trend counts when |slope| > significance x its standard error
  double tolerance = 0.05;    // largest change over a window that the trend may make, / mean
  double stopped_ke = 1e-5;   // KE per moving grain (m g d) below which the pile is at rest
  double flowing_ke = 1e-3;   // KE per moving grain above which the pile counts as flowing
  int unstable_windows = 3;   // consecutive windows of growth above tolerance: accelerating
  double liftoff_rise = 0.5;  // centre of mass risen by this fraction of its height: lifting off
  enum class StopWhen { Never, Steady, Stopped, Settled } stop_when = StopWhen::Never;
  double sample_time = 0.0;  // with stop_when steady/settled: keep running this long afterwards
};

// Depth profiles (docs/output-format.md): sampled on the device every sample_every steps from
// the start, averaged over windows of `window` time units.
struct ProfileSettings {
  long sample_every = 0;   // steps between samples; 0: no profiles
  double bin_width = 0.5;  // in d
  double window = 10.0;    // time units per averaging window
  enum class Start { Time, Steady } start = Start::Time;
  double start_time = 0.0;  // start = "time": the first sample's earliest time
  bool stress = true;       // sample the contact stress (the virial) as well
  enum class Method { Bins, Gaussian } method = Method::Bins;
  double gaussian_width = 0.5;  // method = "gaussian": the kernel's standard deviation, in d
  double z_max = 0.0;           // top of the profiles above the base; 0: 2.5 H + 5 d
  bool enabled() const { return sample_every > 0; }
};

struct OutputSettings {
  std::string dir = "out";
  long dump_every = 0;  // 0: no periodic dumps
  bool dump_final = true;
  long snapshot_every = 0;    // particle snapshots (snapshots/, linked from run.h5) every this many steps; 0: none
  long checkpoint_every = 0;  // checkpoint.bin every this many steps; 0: none by step count
  // checkpoint.bin every this many minutes of wall time, and at the end; 0: none by the clock
  // (SIGINT and SIGTERM write one either way)
  double checkpoint_minutes = 15.0;
  bool checkpoints() const { return checkpoint_every > 0 || checkpoint_minutes > 0; }
};

struct Scene {
  std::string path;  // the scene file
  std::string name;
  int dimension = 3;
  ParticleSettings particles;
  ContactSettings contact;
  double gravity = 1.0;
  double theta_degrees = 0.0;
  bool built = false;  // base and pile made by bagnold (no lammps_data)
  BaseSettings base;
  PileSettings pile;
  std::vector<TiltSegment> tilt;  // empty: theta stays at gravity.theta
  SteadySettings steady;
  ProfileSettings profiles;
  RunSettings run;
  OutputSettings output;

  // Collision time of two moving particles of mass m under Model L (paper, Table 1 note).
  static double collision_time(double kn, double gamma_n, double m);
  // gamma_n giving restitution e for two moving particles of mass m under Model L.
  static double damping_for_restitution(double kn, double e, double m);
  // Turn the settings given relative to the grains (contact.restitution, run.steps_per_collision)
  // into gamma_n and dt for the lightest moving grains, of mass m_min. Idempotent.
  void resolve_for_grains(double m_min);
  std::string resolved_toml() const;  // every setting, defaults included

  std::map<std::string, long> key_lines;  // where each key stood in the file ("contact.kn" -> 12)
  // Throw a SceneError about a key, pointing at its line (or at the file when it was defaulted).
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
};

// Parse and validate; throws SceneError. Checks that need the particles come later (Simulation).
// Each override "table.key=value" (a TOML value: 22.5, "H", [1, 2]) replaces or adds that key
// before validation, as if it stood in the file (`bagnold run --set`, `bagnold sweep`).
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});

// An error message "file:line: key 'k': what".
std::string scene_error_text(const std::string& file, long line, const std::string& key, const std::string& what);

}  // namespace bagnold
