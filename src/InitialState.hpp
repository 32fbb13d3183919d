#pragma once
// A host-side particle state: what a reader produces and what output writes.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "../kernels/Box.hpp"
#include "../kernels/GlobalId.hpp"

namespace bagnold {

struct HostParticles {
  Box box;
  std::vector<std::array<double, 3>> x, v, omega;
  std::vector<std::array<int, 3>> image;
  std::vector<double> radius, mass;
  std::vector<int> type;
  std::vector<GlobalId> gid;
  std::vector<std::uint8_t> frozen;
  std::vector<long> source_line;  // line in the file each particle came from (0 when made in code)

  size_t size() const { return x.size(); }
  void add(GlobalId id, int t, double r, double m, std::array<double, 3> pos) {
    gid.push_back(id); type.push_back(t); radius.push_back(r); mass.push_back(m);
    x.push_back(pos); v.push_back({0, 0, 0}); omega.push_back({0, 0, 0}); image.push_back({0, 0, 0});
    frozen.push_back(0); source_line.push_back(0);
  }
};

// LAMMPS data file, atom_style sphere ("id type diameter density x y z [ix iy iz]") with an
// optional Velocities section ("id vx vy vz wx wy wz"); plain or gzip-compressed.
// Masses follow LAMMPS: m = 4/3 pi R^3 density. Throws SceneError naming the file and line.
HostParticles read_lammps_data(const std::string& path);

// LAMMPS data file that read_lammps_data (and LAMMPS's read_data with atom_style sphere) reads
// back: atoms sorted by id with image flags, and a Velocities section. A run's final.data
// starts another run where this one ended (a warm start with other settings).
void write_lammps_data(const std::string& path, const std::string& title, const HostParticles& p);

// LAMMPS-style text dump, sorted by id: "id type x y z vx vy vz omegax omegay omegaz".
void write_lammps_dump(const std::string& path, long step, const HostParticles& p);

}  // namespace bagnold
