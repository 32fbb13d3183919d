#pragma once
// Reading LAMMPS's output (log thermo table, text dumps) and comparing a bagnold run with it.
#include <array>
#include <map>
#include <string>
#include <unordered_map>

#include "scene/InitialState.hpp"

namespace bagnold {

// step -> {KinEng, c_1} from the thermo table of a LAMMPS log ("Step ... KinEng c_1 ..." header).
std::map<long, std::array<double, 2>> read_lammps_log_energies(const std::string& path);

// step -> {ke_trans, ke_rot} from a bagnold thermo.csv.
std::map<long, std::array<double, 2>> read_thermo_csv(const std::string& path);

struct DumpFrame {
  long step = 0;
  Box box;
  std::unordered_map<GlobalId, std::array<double, 9>> atoms;  // x, v, omega
};
// The last frame of a LAMMPS text dump with columns id x y z vx vy vz omegax omegay omegaz among
// its columns, in any order (plain or .gz).
DumpFrame read_lammps_dump(const std::string& path);

struct StateDifference {
  double rms_position = 0, max_position = 0;  // minimum image in periodic directions
  double rms_velocity = 0, rms_omega = 0;
  long compared = 0, missing = 0;
};
StateDifference compare_states(const DumpFrame& a, const DumpFrame& b);

DumpFrame to_frame(const HostParticles& p, long step);

}  // namespace bagnold
