#include "Scene.hpp"

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace bagnold {

std::string scene_error_text(const std::string& file, long line, const std::string& key, const std::string& what) {
  std::ostringstream s;
  s << file;
  if (line > 0) s << ":" << line;
  s << ": ";
  if (!key.empty()) s << "key '" << key << "': ";
  s << what;
  return s.str();
}

namespace {

// Reads one table, remembering which keys were used so that the rest can be reported unknown.
class TableReader {
 public:
  TableReader(const std::string& file, const toml::table* table, std::string prefix, long line,
              std::map<std::string, long>* lines)
      : file_(file), table_(table), prefix_(std::move(prefix)), line_(line), lines_(lines) {}

  bool has(const std::string& key) const { return table_ && table_->contains(key); }
  void mark_used(const std::string& key) { used_.insert(key); }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    throw SceneError(scene_error_text(file_, line_of(key), full(key), what));
  }

  double number(const std::string& key, double fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    if (n->is_number()) return n->value<double>().value();
    if (n->is_string()) {  // a fraction such as "2/7"
      const std::string s = n->value<std::string>().value();
      double a = 0, b = 0;
      char slash = 0, extra = 0;
      std::istringstream in(s);
      if ((in >> a >> slash >> b) && slash == '/' && !(in >> extra) && b != 0) return a / b;
      fail(key, "expected a number or a fraction like \"2/7\", got \"" + s + "\"");
    }
    fail(key, std::string("expected a number, got a ") + type_name(*n));
  }
  double number_in(const std::string& key, double fallback, double lo, double hi, bool lo_open = false) {
    const double x = number(key, fallback);
    if (!std::isfinite(x) || x < lo || x > hi || (lo_open && x == lo)) {
      std::ostringstream s;
      s << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "], got " << x;
      fail(key, s.str());
    }
    return x;
  }
  long integer_in(const std::string& key, long fallback, long lo, long hi) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    if (!n->is_integer()) fail(key, std::string("expected an integer, got a ") + type_name(*n));
    const long x = static_cast<long>(n->value<int64_t>().value());
    if (x < lo || x > hi) {
      std::ostringstream s;
      s << "must be in [" << lo << ", " << hi << "], got " << x;
      fail(key, s.str());
    }
    return x;
  }
  bool boolean(const std::string& key, bool fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    if (!n->is_boolean()) fail(key, std::string("expected true or false, got a ") + type_name(*n));
    return n->value<bool>().value();
  }
  std::string string(const std::string& key, const std::string& fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    if (!n->is_string()) fail(key, std::string("expected a string, got a ") + type_name(*n));
    return n->value<std::string>().value();
  }
  template <class Enum>
  Enum choice(const std::string& key, Enum fallback, const std::vector<std::pair<std::string, Enum>>& options) {
    if (!has(key)) {
      used_.insert(key);
      return fallback;
    }
    const std::string s = string(key, "");
    std::string names;
    for (const auto& [name, value] : options) {
      if (name == s) return value;
      names += (names.empty() ? "\"" : ", \"") + name + "\"";
    }
    fail(key, "unknown value \"" + s + "\" (expected one of " + names + ")");
  }
  std::vector<int> integers(const std::string& key, const std::vector<int>& fallback) {
    const toml::node* n = node(key);
    if (!n) return fallback;
    const toml::array* a = n->as_array();
    if (!a) fail(key, std::string("expected an array of integers, got a ") + type_name(*n));
    std::vector<int> out;
    for (const toml::node& e : *a) {
      if (!e.is_integer()) fail(key, "expected an array of integers");
      out.push_back(static_cast<int>(e.value<int64_t>().value()));
    }
    return out;
  }
  long line_of(const std::string& key) const {
    if (table_) {
      if (const toml::node* n = table_->get(key)) return static_cast<long>(n->source().begin.line);
    }
    return line_;
  }
  // Every key present but never asked for is a mistake (a typo, or a setting bagnold lacks).
  void reject_unknown_keys() const {
    if (!table_) return;
    for (auto&& [k, v] : *table_) {
      const std::string key(k.str());
      if (!used_.count(key))
        throw SceneError(scene_error_text(file_, static_cast<long>(k.source().begin.line), full(key), "unknown key"));
    }
  }
  std::string full(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }

 private:
  const toml::node* node(const std::string& key) {
    used_.insert(key);
    const toml::node* n = table_ ? table_->get(key) : nullptr;
    if (n && lines_) (*lines_)[full(key)] = static_cast<long>(n->source().begin.line);
    return n;
  }
  static const char* type_name(const toml::node& n) {
    switch (n.type()) {
      case toml::node_type::table: return "table";
      case toml::node_type::array: return "array";
      case toml::node_type::string: return "string";
      case toml::node_type::integer: return "integer";
      case toml::node_type::floating_point: return "floating-point number";
      case toml::node_type::boolean: return "boolean";
      default: return "date or time";
    }
  }
  std::string file_;
  const toml::table* table_;
  std::string prefix_;
  long line_;
  std::map<std::string, long>* lines_;
  std::set<std::string> used_;
};

}  // namespace

void Scene::fail(const std::string& key, const std::string& what) const {
  const auto it = key_lines.find(key);
  throw SceneError(scene_error_text(path, it == key_lines.end() ? 0 : it->second, key,
                                    it == key_lines.end() ? what + " (default value)" : what));
}

double Scene::collision_time(double kn, double gamma_n, double m) {
  const double w2 = 2.0 * kn / m - 0.25 * gamma_n * gamma_n;
  return w2 > 0 ? M_PI / std::sqrt(w2) : INFINITY;
}

Scene load_scene(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw SceneError(path + ": scene file not found");
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw SceneError(scene_error_text(path, static_cast<long>(e.source().begin.line), "", std::string(e.description())));
  }
  Scene s;
  s.path = path;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  TableReader top(path, &root, "", 1, &s.key_lines);
  auto sub = [&](const std::string& name) {
    const toml::node* n = root.get(name);
    if (n && !n->is_table()) top.fail(name, "expected a table [" + name + "]");
    top.mark_used(name);
    return TableReader(path, n ? n->as_table() : nullptr, name, top.line_of(name), &s.key_lines);
  };

  s.name = top.string("name", std::filesystem::path(path).stem().string());
  s.dimension = static_cast<int>(top.integer_in("dimension", 3, 2, 3));
  if (s.dimension != 3) top.fail("dimension", "only dimension = 3 is available in this version");

  TableReader particles = sub("particles");
  {
    const std::string data = particles.string("lammps_data", "");
    if (data.empty()) particles.fail("lammps_data", "a scene needs a starting state: set particles.lammps_data");
    const std::filesystem::path p = std::filesystem::path(data).is_absolute() ? std::filesystem::path(data) : dir / data;
    if (!std::filesystem::is_regular_file(p)) particles.fail("lammps_data", "file not found: " + p.string());
    s.particles.lammps_data = p.string();
    s.particles.frozen_types = particles.integers("frozen_types", {});
    s.particles.max_initial_overlap = particles.number_in("max_initial_overlap", 0.05, 0.0, 0.5);
    s.particles.position_jitter = particles.number_in("position_jitter", 0.0, 0.0, 0.1);
    s.particles.seed = static_cast<std::uint64_t>(particles.integer_in("seed", 1, 0, INT64_MAX));
  }

  TableReader contact = sub("contact");
  {
    ContactSettings& c = s.contact;
    c.model = contact.choice<ContactModel>("model", ContactModel::L, {{"L", ContactModel::L}, {"H", ContactModel::H}});
    c.kn = contact.number_in("kn", 2e5, 0.0, 1e12, true);
    c.gamma_n = contact.number_in("gamma_n", 50.0, 0.0, 1e9);
    c.kt_over_kn = contact.number_in("kt_over_kn", 2.0 / 7.0, 0.0, 10.0);
    c.gamma_t_over_gamma_n = contact.number_in("gamma_t_over_gamma_n", 0.0, 0.0, 10.0);
    c.mu = contact.number_in("mu", 0.5, 0.0, 100.0);
    c.rotation = contact.boolean("rotation", true);
    // A convention preset sets both LAMMPS/paper differences; the two keys can still override it.
    const std::string preset = contact.choice<std::string>("convention", "paper", {{"paper", "paper"}, {"lammps", "lammps"}});
    const bool lammps = preset == "lammps";
    c.lever_arm = contact.choice<LeverArm>("lever_arm", lammps ? LeverArm::Radius : LeverArm::HalfDistance,
                                           {{"half_distance", LeverArm::HalfDistance}, {"radius", LeverArm::Radius}});
    c.history_update = contact.choice<HistoryUpdate>("history_update", lammps ? HistoryUpdate::Lammps : HistoryUpdate::Paper,
                                                     {{"paper", HistoryUpdate::Paper}, {"lammps", HistoryUpdate::Lammps}});
    c.truncate_history = contact.boolean("truncate_history", true);
  }

  TableReader gravity = sub("gravity");
  s.gravity = gravity.number_in("g", 1.0, 0.0, 1e6);
  s.theta_degrees = gravity.number_in("theta", 0.0, -90.0, 90.0);

  TableReader run = sub("run");
  s.run.dt = run.number_in("dt", 1e-4, 0.0, 1.0, true);
  s.run.steps = run.integer_in("steps", 1000, 0, INT64_MAX / 2);
  s.run.skin = run.number_in("skin", 0.1, 0.0, 10.0, true);
  s.run.thermo_every = run.integer_in("thermo_every", 100, 1, INT64_MAX / 2);
  s.run.inertia_factor = run.choice<double>("inertia", 0.4, {{"sphere", 0.4}});

  TableReader output = sub("output");
  s.output.dir = output.string("dir", "out/" + s.name);
  s.output.dump_every = output.integer_in("dump_every", 0, 0, INT64_MAX / 2);
  s.output.dump_final = output.boolean("dump_final", true);

  for (const TableReader* t : {&particles, &contact, &gravity, &run, &output}) t->reject_unknown_keys();
  top.reject_unknown_keys();
  return s;
}

std::string Scene::resolved_toml() const {
  std::ostringstream o;
  o.precision(17);
  auto q = [](const std::string& s) { return "\"" + s + "\""; };
  o << "# resolved configuration of " << path << " (every setting, defaults included)\n";
  o << "name = " << q(name) << "\ndimension = " << dimension << "\n\n[particles]\n";
  o << "lammps_data = " << q(particles.lammps_data) << "\nfrozen_types = [";
  for (size_t i = 0; i < particles.frozen_types.size(); ++i) o << (i ? ", " : "") << particles.frozen_types[i];
  o << "]\nmax_initial_overlap = " << particles.max_initial_overlap << "\nposition_jitter = " << particles.position_jitter
    << "\nseed = " << particles.seed << "\n\n[contact]\n";
  o << "model = " << q(contact.model == ContactModel::L ? "L" : "H") << "\nkn = " << contact.kn
    << "\ngamma_n = " << contact.gamma_n << "\nkt_over_kn = " << contact.kt_over_kn
    << "\ngamma_t_over_gamma_n = " << contact.gamma_t_over_gamma_n << "\nmu = " << contact.mu
    << "\nrotation = " << (contact.rotation ? "true" : "false")
    << "\nlever_arm = " << q(contact.lever_arm == LeverArm::Radius ? "radius" : "half_distance")
    << "\nhistory_update = " << q(contact.history_update == HistoryUpdate::Lammps ? "lammps" : "paper")
    << "\ntruncate_history = " << (contact.truncate_history ? "true" : "false") << "\n\n[gravity]\n";
  o << "g = " << gravity << "\ntheta = " << theta_degrees << "\n\n[run]\n";
  o << "dt = " << run.dt << "\nsteps = " << run.steps << "\nskin = " << run.skin << "\nthermo_every = " << run.thermo_every
    << "\ninertia = \"sphere\"\n\n[output]\n";
  o << "dir = " << q(output.dir) << "\ndump_every = " << output.dump_every
    << "\ndump_final = " << (output.dump_final ? "true" : "false") << "\n";
  return o.str();
}

}  // namespace bagnold
