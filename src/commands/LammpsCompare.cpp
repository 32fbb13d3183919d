#include "commands/LammpsCompare.hpp"

#include "base/TextLines.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace bagnold {

namespace {

std::vector<std::string> read_lines(const std::string& path) {
  TextLines in(path);
  std::vector<std::string> lines;
  std::string line;
  while (in.next(line)) lines.push_back(line);
  return lines;
}

}  // namespace

std::map<long, std::array<double, 2>> read_lammps_log_energies(const std::string& path) {
  std::map<long, std::array<double, 2>> out;
  int c_step = -1, c_ke = -1, c_rot = -1;
  size_t n_cols = 0;
  for (const std::string& line : read_lines(path)) {
    const auto w = split_words(line);
    if (!w.empty() && w[0] == "Step") {
      c_step = c_ke = c_rot = -1;
      for (size_t i = 0; i < w.size(); ++i) {
        if (w[i] == "Step") c_step = static_cast<int>(i);
        if (w[i] == "KinEng") c_ke = static_cast<int>(i);
        if (w[i] == "c_1") c_rot = static_cast<int>(i);
      }
      n_cols = w.size();
      continue;
    }
    if (c_step < 0 || w.size() != n_cols) {
      if (!w.empty() && w[0] == "Loop") c_step = -1;
      continue;
    }
    try {
      out[std::stol(w[c_step])] = {c_ke >= 0 ? std::stod(w[c_ke]) : NAN, c_rot >= 0 ? std::stod(w[c_rot]) : NAN};
    } catch (const std::exception&) {
      c_step = -1;
    }
  }
  if (out.empty()) throw std::runtime_error(path + ": no thermo table with Step and KinEng columns");
  return out;
}

std::map<long, std::array<double, 2>> read_thermo_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  std::string header;
  std::getline(in, header);
  if (header.rfind("step,time,ke_trans,ke_rot", 0) != 0) throw std::runtime_error(path + ": not a bagnold thermo.csv");
  std::map<long, std::array<double, 2>> out;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string step, time, ke, rot;
    std::getline(s, step, ',');
    std::getline(s, time, ',');
    std::getline(s, ke, ',');
    std::getline(s, rot, ',');
    out[std::stol(step)] = {std::stod(ke), std::stod(rot)};
  }
  return out;
}

DumpFrame read_lammps_dump(const std::string& path) {
  const auto lines = read_lines(path);
  DumpFrame frame;
  size_t i = 0;
  auto expect = [&](const std::string& prefix) {
    if (i >= lines.size() || lines[i].rfind(prefix, 0) != 0)
      throw std::runtime_error(path + ":" + std::to_string(i + 1) + ": expected '" + prefix + "'");
    ++i;
  };
  while (i < lines.size()) {  // every frame in turn: the last one is returned
    frame = DumpFrame{};
    expect("ITEM: TIMESTEP");
    frame.step = std::stol(lines.at(i++));
    expect("ITEM: NUMBER OF ATOMS");
    const long n = std::stol(lines.at(i++));
    expect("ITEM: BOX BOUNDS");
    const auto flags = split_words(lines[i - 1]);
    for (int d = 0; d < 3; ++d) {
      const auto w = split_words(lines.at(i++));
      frame.box.lo[d] = std::stod(w.at(0));
      frame.box.hi[d] = std::stod(w.at(1));
      frame.box.periodic[d] = flags.size() > static_cast<size_t>(3 + d) && flags[3 + d] == "pp";
    }
    expect("ITEM: ATOMS");
    // columns by name, as LAMMPS allows them in any order (bagnold's dumps add radius)
    const auto names = split_words(lines[i - 1]);
    const char* wanted[] = {"id", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz"};
    std::array<size_t, 10> column{};
    for (int c = 0; c < 10; ++c) {
      const auto at = std::find(names.begin() + 2, names.end(), wanted[c]);
      if (at == names.end())
        throw std::runtime_error(path + ":" + std::to_string(i) + ": the ATOMS line has no column '" + wanted[c] + "'");
      column[c] = static_cast<size_t>(at - names.begin() - 2);
    }
    for (long k = 0; k < n; ++k, ++i) {
      if (i >= lines.size()) throw std::runtime_error(path + ": fewer atoms than announced");
      const auto w = split_words(lines[i]);
      if (w.size() != names.size() - 2)
        throw std::runtime_error(path + ":" + std::to_string(i + 1) + ": expected " + std::to_string(names.size() - 2) +
                                 " columns");
      std::array<double, 9> a{};
      for (int c = 0; c < 9; ++c) a[c] = std::stod(w[column[1 + c]]);
      frame.atoms[std::stol(w[column[0]])] = a;
    }
  }
  return frame;
}

StateDifference compare_states(const DumpFrame& a, const DumpFrame& b) {
  StateDifference d;
  double sx = 0, sv = 0, sw = 0;
  for (const auto& [id, pa] : a.atoms) {
    const auto it = b.atoms.find(id);
    if (it == b.atoms.end()) {
      ++d.missing;
      continue;
    }
    const auto& pb = it->second;
    double dx2 = 0, dv2 = 0, dw2 = 0;
    for (int k = 0; k < 3; ++k) {
      double dx = pa[k] - pb[k];
      if (a.box.periodic[k]) {
        const double L = a.box.hi[k] - a.box.lo[k];
        dx -= L * std::round(dx / L);
      }
      dx2 += dx * dx;
      dv2 += (pa[3 + k] - pb[3 + k]) * (pa[3 + k] - pb[3 + k]);
      dw2 += (pa[6 + k] - pb[6 + k]) * (pa[6 + k] - pb[6 + k]);
    }
    sx += dx2;
    sv += dv2;
    sw += dw2;
    d.max_position = std::max(d.max_position, std::sqrt(dx2));
    ++d.compared;
  }
  d.missing += static_cast<long>(b.atoms.size()) - d.compared;
  if (d.compared > 0) {
    d.rms_position = std::sqrt(sx / d.compared);
    d.rms_velocity = std::sqrt(sv / d.compared);
    d.rms_omega = std::sqrt(sw / d.compared);
  }
  return d;
}

DumpFrame to_frame(const HostParticles& p, long step) {
  DumpFrame f;
  f.step = step;
  f.box = p.box;
  for (size_t i = 0; i < p.size(); ++i)
    f.atoms[p.gid[i]] = {p.x[i][0], p.x[i][1],     p.x[i][2],     p.v[i][0],    p.v[i][1],
                         p.v[i][2], p.omega[i][0], p.omega[i][1], p.omega[i][2]};
  return f;
}

}  // namespace bagnold
