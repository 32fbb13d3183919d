#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include "base/AtomicFile.hpp"
#include "scene/InitialState.hpp"
#include "scene/Scene.hpp"
#include "base/TextLines.hpp"
#include "io/LammpsData.hpp"

namespace bagnold {

namespace {

// Data-file lines, with errors that name the file and the line.
class LineReader : public TextLines {
 public:
  explicit LineReader(const std::string& path) : TextLines(open_checked(path)) {}
  [[noreturn]] void fail(const std::string& what) const { fail_at(number(), what); }
  [[noreturn]] void fail_at(long line, const std::string& what) const {
    throw SceneError(path() + ":" + std::to_string(line) + ": " + what);
  }

 private:
  static const std::string& open_checked(const std::string& path) {
    if (!std::filesystem::is_regular_file(path)) throw SceneError(path + ": cannot open LAMMPS data file");
    return path;
  }
};

std::string strip_comment(const std::string& s) {
  const auto hash = s.find('#');
  std::string t = hash == std::string::npos ? s : s.substr(0, hash);
  const auto b = t.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = t.find_last_not_of(" \t");
  return t.substr(b, e - b + 1);
}

double to_double(const LineReader& in, const std::string& w) {
  char* end = nullptr;
  const double x = std::strtod(w.c_str(), &end);
  if (end == w.c_str() || *end != '\0' || !std::isfinite(x)) in.fail("not a finite number: '" + w + "'");
  return x;
}
long to_long(const LineReader& in, const std::string& w) {
  char* end = nullptr;
  const long x = std::strtol(w.c_str(), &end, 10);
  if (end == w.c_str() || *end != '\0') in.fail("not an integer: '" + w + "'");
  return x;
}

// The header line "N atoms".
bool is_atom_count(const std::vector<std::string>& w) { return w.size() == 2 && w[1] == "atoms"; }

}  // namespace

long lammps_data_atom_count(const std::string& path) {
  LineReader in(path);
  std::string line;
  in.next(line);  // the first line is a title
  while (in.next(line)) {
    const std::string t = strip_comment(line);
    if (t.empty()) continue;
    const auto w = split_words(t);
    if (is_atom_count(w)) return to_long(in, w[0]);
    if (w[0] == "Atoms" || w[0] == "Velocities") break;  // the sections: the header is over
  }
  return 0;  // read_lammps_data names what is missing
}

HostParticles read_lammps_data(const std::string& path, long keep_first, long keep_count) {
  LineReader in(path);
  HostParticles p;
  std::string line;
  in.next(line);  // the first line is a title
  long n_atoms = -1;
  bool have_box[3] = {false, false, false};
  std::string section;
  // header
  while (in.next(line)) {
    const std::string t = strip_comment(line);
    if (t.empty()) continue;
    const auto w = split_words(t);
    if (is_atom_count(w)) {
      if (n_atoms >= 0) in.fail("a second 'N atoms' line");  // (the ranks' shares count from the first)
      n_atoms = to_long(in, w[0]);
      continue;
    }
    if (w.size() == 3 && w[1] == "atom" && w[2] == "types") continue;
    if (w.size() == 4 && (w[2] == "xlo" || w[2] == "ylo" || w[2] == "zlo")) {
      const int d = w[2][0] - 'x';
      p.box.lo[d] = to_double(in, w[0]);
      p.box.hi[d] = to_double(in, w[1]);
      if (!(p.box.hi[d] > p.box.lo[d])) in.fail("box " + w[2] + " " + w[3] + ": upper bound must exceed lower bound");
      have_box[d] = true;
      continue;
    }
    if (w.size() == 6 && w[3] == "xy") in.fail("triclinic boxes are not supported");
    if (w[0] == "Atoms" || w[0] == "Velocities") {
      section = w[0];
      break;
    }
    in.fail("unrecognised header line '" + t + "'");
  }
  if (n_atoms < 0) in.fail("the header has no 'N atoms' line");
  for (int d = 0; d < 3; ++d)
    if (!have_box[d]) in.fail(std::string("the header has no '") + char('x' + d) + "lo " + char('x' + d) + "hi' line");

  // the kept atoms by id; every atom's id and line, to find repeated ids and velocities of atoms
  // that are not there (8 + 8 bytes an atom, not a whole atom's)
  const long keep_last = keep_count < 0 ? n_atoms : keep_first + keep_count;
  std::unordered_map<GlobalId, size_t> index_of;
  std::vector<std::pair<GlobalId, long>> id_lines;
  bool had_atoms = false;
  while (!section.empty()) {
    const std::string current = section;
    section.clear();
    if (current == "Atoms") {
      if (had_atoms) in.fail("a second Atoms section");
      had_atoms = true;
      p.x.reserve(std::max(0L, std::min(keep_last, n_atoms) - keep_first));
      id_lines.reserve(n_atoms);
    } else if (!had_atoms) {
      in.fail("the Velocities section comes before the Atoms section");
    }
    long seen = 0;
    while (in.next(line)) {
      const std::string t = strip_comment(line);
      if (t.empty()) continue;
      const auto w = split_words(t);
      if (w.size() == 1 && (w[0] == "Velocities" || w[0] == "Atoms")) {
        section = w[0];
        break;
      }
      if (w.size() == 1) in.fail("unsupported section '" + w[0] + "'");
      if (current == "Atoms") {
        if (w.size() != 7 && w.size() != 10)
          in.fail("an atom_style sphere line has 7 or 10 columns (id type diameter density x y z [ix iy iz]), found " +
                  std::to_string(w.size()));
        const GlobalId id = to_long(in, w[0]);
        if (id < 1) in.fail("atom ids start at 1");
        const double diameter = to_double(in, w[2]), density = to_double(in, w[3]);
        if (!(diameter > 0)) in.fail("diameter must be positive");
        if (!(density > 0)) in.fail("density must be positive");
        const double r = 0.5 * diameter;
        const int type = static_cast<int>(to_long(in, w[1]));
        const std::array<double, 3> x = {to_double(in, w[4]), to_double(in, w[5]), to_double(in, w[6])};
        std::array<int, 3> image = {0, 0, 0};
        if (w.size() == 10)
          image = {static_cast<int>(to_long(in, w[7])), static_cast<int>(to_long(in, w[8])),
                   static_cast<int>(to_long(in, w[9]))};
        id_lines.emplace_back(id, in.number());
        if (seen >= keep_first && seen < keep_last) {
          index_of[id] = p.x.size();
          p.add(id, type, r, 4.0 * M_PI / 3.0 * r * r * r * density, x);
          p.source_line.back() = in.number();
          p.image.back() = image;
        }
      } else {
        if (w.size() != 7) in.fail("a Velocities line for atom_style sphere has 7 columns (id vx vy vz wx wy wz)");
        const GlobalId id = to_long(in, w[0]);
        const std::array<double, 3> v = {to_double(in, w[1]), to_double(in, w[2]), to_double(in, w[3])};
        const std::array<double, 3> omega = {to_double(in, w[4]), to_double(in, w[5]), to_double(in, w[6])};
        const auto it = index_of.find(id);
        if (it != index_of.end()) {
          p.v[it->second] = v, p.omega[it->second] = omega;
        } else if (!std::binary_search(id_lines.begin(), id_lines.end(), std::make_pair(id, 0L),
                                       [](const auto& a, const auto& b) { return a.first < b.first; })) {
          in.fail("velocity for unknown atom id " + w[0]);
        }
      }
      ++seen;
    }
    if (current == "Atoms") {
      // an id given twice: named at its second line (the earliest such line)
      std::sort(id_lines.begin(), id_lines.end());
      long repeated = 0;
      for (size_t k = 1; k < id_lines.size(); ++k)
        if (id_lines[k].first == id_lines[k - 1].first && (repeated == 0 || id_lines[k].second < repeated))
          repeated = id_lines[k].second;
      if (repeated > 0) {
        GlobalId id = 0;
        for (size_t k = 1; k < id_lines.size(); ++k)
          if (id_lines[k].second == repeated) id = id_lines[k].first;
        in.fail_at(repeated, "atom id " + std::to_string(id) + " appears twice");
      }
      if (seen != n_atoms)
        in.fail("the header says " + std::to_string(n_atoms) + " atoms, the Atoms section has " + std::to_string(seen));
    }
    if (current == "Velocities" && seen != n_atoms)
      in.fail("the Velocities section has " + std::to_string(seen) + " lines for " + std::to_string(n_atoms) +
              " atoms");
  }
  if (!had_atoms && n_atoms > 0) in.fail("no Atoms section");
  return p;
}

namespace {
std::vector<size_t> by_id(const HostParticles& p) {  // output lists grains by id
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p.gid[a] < p.gid[b]; });
  return order;
}
}  // namespace

void write_lammps_dump(const std::string& path, long step, const HostParticles& p) {
  const std::vector<size_t> order = by_id(p);
  AtomicFile file(path);
  std::FILE* f = file.handle();
  std::fprintf(f, "ITEM: TIMESTEP\n%ld\nITEM: NUMBER OF ATOMS\n%zu\nITEM: BOX BOUNDS pp pp fs\n", step, p.size());
  for (int d = 0; d < 3; ++d) std::fprintf(f, "%.16e %.16e\n", p.box.lo[d], p.box.hi[d]);
  std::fprintf(f, "ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz\n");  // OVITO sizes grains by radius
  for (size_t k : order)
    std::fprintf(f, "%lld %d %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                 static_cast<long long>(p.gid[k]), p.type[k], p.radius[k], p.x[k][0], p.x[k][1], p.x[k][2], p.v[k][0],
                 p.v[k][1], p.v[k][2], p.omega[k][0], p.omega[k][1], p.omega[k][2]);
  file.commit();
}

void write_lammps_data(const std::string& path, const std::string& title, const HostParticles& p) {
  const std::vector<size_t> order = by_id(p);
  int types = 0;
  for (int t : p.type) types = std::max(types, t);
  AtomicFile file(path);
  std::FILE* f = file.handle();
  std::fprintf(f, "%s\n\n%zu atoms\n%d atom types\n", title.c_str(), p.size(), types);
  for (int d = 0; d < 3; ++d) std::fprintf(f, "%.17g %.17g %clo %chi\n", p.box.lo[d], p.box.hi[d], 'x' + d, 'x' + d);
  std::fprintf(f, "\nAtoms # sphere\n\n");
  for (size_t k : order) {
    const double r = p.radius[k];
    std::fprintf(f, "%lld %d %.17g %.17g %.17g %.17g %.17g %d %d %d\n", static_cast<long long>(p.gid[k]), p.type[k],
                 2 * r, p.mass[k] / (4.0 * M_PI / 3.0 * r * r * r), p.x[k][0], p.x[k][1], p.x[k][2], p.image[k][0],
                 p.image[k][1], p.image[k][2]);
  }
  std::fprintf(f, "\nVelocities\n\n");
  for (size_t k : order)
    std::fprintf(f, "%lld %.17g %.17g %.17g %.17g %.17g %.17g\n", static_cast<long long>(p.gid[k]), p.v[k][0],
                 p.v[k][1], p.v[k][2], p.omega[k][0], p.omega[k][1], p.omega[k][2]);
  file.commit();
}

}  // namespace bagnold
