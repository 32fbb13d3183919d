#pragma once
// A scene: one TOML file parsed once into this typed, validated configuration (reduced units:
// lengths in d, times in sqrt(d/g), masses in m). Every mistake is a SceneError naming the file,
// the line and the key.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "../kernels/Effects.hpp"

namespace bagnold {

struct SceneError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class ContactModel { L, H };  // Silbert's Model L (linear) and Model H (Hertz)

struct ContactSettings {
  ContactModel model = ContactModel::L;
  double kn = 2e5;
  double gamma_n = 50.0;
  double kt_over_kn = 2.0 / 7.0;
  double gamma_t_over_gamma_n = 0.0;
  double mu = 0.5;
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
  std::string lammps_data;        // resolved path
  std::vector<int> frozen_types;  // LAMMPS types that form the frozen base
  double max_initial_overlap = 0.05;  // of the smaller diameter
  double position_jitter = 0.0;       // uniform random shift of moving particles, in d
  std::uint64_t seed = 1;
};

struct RunSettings {
  double dt = 1e-4;
  long steps = 1000;
  double skin = 0.1;
  long thermo_every = 100;
  double inertia_factor = 0.4;  // I = factor m R^2: 2/5 for spheres
};

struct OutputSettings {
  std::string dir = "out";
  long dump_every = 0;  // 0: no periodic dumps
  bool dump_final = true;
};

struct Scene {
  std::string path;  // the scene file
  std::string name;
  int dimension = 3;
  ParticleSettings particles;
  ContactSettings contact;
  double gravity = 1.0;
  double theta_degrees = 0.0;
  RunSettings run;
  OutputSettings output;

  // Collision time of two moving particles of mass m under Model L (paper, Table 1 note).
  static double collision_time(double kn, double gamma_n, double m);
  std::string resolved_toml() const;  // every setting, defaults included

  std::map<std::string, long> key_lines;  // where each key stood in the file ("contact.kn" -> 12)
  // Throw a SceneError about a key, pointing at its line (or at the file when it was defaulted).
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;
};

// Parse and validate; throws SceneError. Checks that need the particles come later (Simulation).
Scene load_scene(const std::string& path);

// An error message "file:line: key 'k': what".
std::string scene_error_text(const std::string& file, long line, const std::string& key, const std::string& what);

}  // namespace bagnold
