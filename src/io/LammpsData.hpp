#pragma once
// LAMMPS's file formats for grains: data files in and out, text dumps out.
#include <string>

#include "scene/InitialState.hpp"

namespace bagnold {

// LAMMPS data file, atom_style sphere ("id type diameter density x y z [ix iy iz]") with an
// optional Velocities section ("id vx vy vz wx wy wz"); plain or gzip-compressed.
// Masses follow LAMMPS: m = 4/3 pi R^3 density. Throws SceneError naming the file and line.
// Every atom is read and checked; only the atoms [keep_first, keep_first + keep_count) of the
// Atoms section are kept (count -1: all), so that each rank can hold its own share.
HostParticles read_lammps_data(const std::string& path, long keep_first = 0, long keep_count = -1);

// The atom count of a LAMMPS data file's header, without reading its sections (0 if the header
// has none: read_lammps_data then says what is wrong).
long lammps_data_atom_count(const std::string& path);

// LAMMPS data file that read_lammps_data (and LAMMPS's read_data with atom_style sphere) reads
// back: atoms sorted by id with image flags, and a Velocities section. A run's final.data
// starts another run where this one ended (a warm start with other settings).
void write_lammps_data(const std::string& path, const std::string& title, const HostParticles& p);

// LAMMPS-style text dump, sorted by id: "id type radius x y z vx vy vz omegax omegay omegaz".
void write_lammps_dump(const std::string& path, long step, const HostParticles& p);

}  // namespace bagnold
