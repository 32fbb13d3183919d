#include "scene/Scene.hpp"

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
  if (line < 0) s << " (--set)";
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
              std::map<std::string, long>* lines, const std::set<std::string>* overridden)
      : file_(file), table_(table), prefix_(std::move(prefix)), line_(line), lines_(lines), overridden_(overridden) {}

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
    if (overridden_ && overridden_->count(full(key))) return -1;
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
    if (n && lines_) (*lines_)[full(key)] = line_of(key);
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
  const std::set<std::string>* overridden_;
  std::set<std::string> used_;
};

}  // namespace

void Scene::fail(const std::string& key, const std::string& what) const {
  const auto it = key_lines.find(key);
  throw SceneError(scene_error_text(path, it == key_lines.end() ? 0 : it->second, key,
                                    it == key_lines.end() ? what + " (default value)" : what));
}

long PileSettings::count(int dimension) const {
  if (grains > 0) return grains;
  const double area = dimension == 3 ? length * width : length;  // in d^2 or d, with d = diameter
  return std::lround(height * area / std::pow(diameter, dimension - 1));
}

double Scene::collision_time(double kn, double gamma_n, double m) {
  const double w2 = 2.0 * kn / m - 0.25 * gamma_n * gamma_n;
  return w2 > 0 ? M_PI / std::sqrt(w2) : INFINITY;
}

double Scene::damping_for_restitution(double kn, double e, double m) {
  // e = exp(-gamma t_col / 2) with t_col = pi / w and w^2 = 2 kn / m - gamma^2 / 4:
  // gamma = -2 w ln(e) / pi, so w^2 (1 + (ln e / pi)^2) = 2 kn / m.
  const double q = std::log(e) / M_PI;
  const double w = std::sqrt(2.0 * kn / m / (1.0 + q * q));
  return -2.0 * w * std::log(e) / M_PI;
}

namespace {
std::string precise_text(double x) {
  std::ostringstream o;
  o.precision(10);
  o << x;
  return o.str();
}
}  // namespace

void Scene::resolve_for_grains(double m_min) {
  if (!std::isfinite(m_min) || m_min <= 0) return;  // nothing moves: nothing collides
  if (std::isfinite(contact.restitution))
    contact.gamma_n = damping_for_restitution(contact.kn, contact.restitution, m_min);
  if (run.steps_per_collision > 0)
    run.dt = collision_time(contact.kn, contact.gamma_n, m_min) / run.steps_per_collision;
}

namespace {

// Returns the dotted key it set.
std::string apply_override(const std::string& path, toml::table& root, const std::string& assignment) {
  const size_t eq = assignment.find('=');
  auto bad = [&](const std::string& what) { throw SceneError(path + ": override '" + assignment + "': " + what); };
  if (eq == std::string::npos || eq == 0) bad("expected KEY=VALUE, e.g. gravity.theta=22");
  std::string key = assignment.substr(0, eq);
  while (!key.empty() && key.back() == ' ') key.pop_back();
  toml::table value;
  try {
    value = toml::parse("v = " + assignment.substr(eq + 1));
  } catch (const toml::parse_error&) {
    // a bare word is taken as a string: model=H
    try {
      value = toml::parse("v = \"" + assignment.substr(eq + 1) + "\"");
    } catch (const toml::parse_error& e) {
      bad("the value is not a TOML value: " + std::string(e.description()));
    }
  }
  toml::table* table = &root;
  size_t start = 0;
  for (size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string part = key.substr(start, dot - start);
    if (part.empty()) bad("empty table name in the key");
    toml::node* n = table->get(part);
    if (!n) n = &table->insert_or_assign(part, toml::table{}).first->second;
    if (!n->is_table()) bad("'" + part + "' is not a table");
    table = n->as_table();
  }
  const std::string leaf = key.substr(start);
  if (leaf.empty()) bad("empty key");
  table->insert_or_assign(leaf, *value.get("v"));
  return key;
}

// The sections of a scene file, each read by its own function, in the order load_scene calls them
// (the first mistake found is the one reported).

void read_particles(Scene& s, TableReader& top, TableReader& particles, const toml::table& root,
                    const std::filesystem::path& dir) {
  const std::string data = particles.string("lammps_data", "");
  s.built = data.empty();
  if (s.built && !root.contains("pile"))
    particles.fail("lammps_data",
                   "a scene needs a starting state: a [pile] table (and optionally [base]) or particles.lammps_data");
  if (!s.built) {
    if (s.dimension == 2)
      top.fail("dimension",
               "a 2D scene builds its own grains ([pile]); LAMMPS 2D data lies in the xy-plane, bagnold's 2D in the "
               "xz-plane");
    if (root.contains("pile"))
      top.fail("pile", "a scene takes its grains either from particles.lammps_data or from [pile], not both");
    if (root.contains("base"))
      top.fail("base", "a scene with particles.lammps_data takes its base from the file: remove [base]");
    const std::filesystem::path p =
        std::filesystem::path(data).is_absolute() ? std::filesystem::path(data) : dir / data;
    if (!std::filesystem::is_regular_file(p)) particles.fail("lammps_data", "file not found: " + p.string());
    // absolute, as warm_start: a run's config.resolved.toml (a restart's scene) names it from anywhere
    s.particles.lammps_data = std::filesystem::absolute(p).lexically_normal().string();
  }
  s.particles.frozen_types = particles.integers("frozen_types", s.built ? std::vector<int>{2} : std::vector<int>{});
  if (s.built && s.particles.frozen_types != std::vector<int>{2})
    particles.fail("frozen_types",
                   "a built scene's base grains are type 2 (frozen_types = [2]); moving grains are type 1");
  s.particles.max_initial_overlap = particles.number_in("max_initial_overlap", 0.05, 0.0, 0.5);
  s.particles.position_jitter = particles.number_in("position_jitter", 0.0, 0.0, 0.1);
  s.particles.seed = static_cast<std::uint64_t>(particles.integer_in("seed", 1, 0, INT64_MAX));
  const std::string warm = particles.string("warm_start", "");
  if (!warm.empty()) {
    std::filesystem::path p = std::filesystem::path(warm).is_absolute() ? std::filesystem::path(warm) : dir / warm;
    if (std::filesystem::is_directory(p)) p /= "checkpoint.bin";
    if (!std::filesystem::is_regular_file(p)) particles.fail("warm_start", "no checkpoint at " + p.string());
    // absolute: the resolved scene in a run folder names the same file (bagnold judge reads it there)
    s.particles.warm_start = std::filesystem::absolute(p).lexically_normal().string();
  }
}

void read_contact(Scene& s, TableReader& contact) {
  ContactSettings& c = s.contact;
  c.model = contact.choice<ContactModel>("model", ContactModel::L, {{"L", ContactModel::L}, {"H", ContactModel::H}});
  c.kn = contact.number_in("kn", 2e5, 0.0, 1e12, true);
  if (contact.has("gamma_n") && contact.has("restitution"))
    contact.fail("restitution", "give either gamma_n or restitution, not both");
  c.gamma_n = contact.number_in("gamma_n", 50.0, 0.0, 1e9);
  if (contact.has("restitution")) c.restitution = contact.number_in("restitution", 0.5, 0.0, 1.0, true);
  c.kt_over_kn = contact.number_in("kt_over_kn", 2.0 / 7.0, 0.0, 10.0);
  c.gamma_t_over_gamma_n = contact.number_in("gamma_t_over_gamma_n", 0.0, 0.0, 10.0);
  c.mu = contact.number_in("mu", 0.5, 0.0, 100.0);
  c.rotation = contact.boolean("rotation", true);
  // A convention preset sets both LAMMPS/paper differences; the two keys can still override it.
  const std::string preset =
      contact.choice<std::string>("convention", "paper", {{"paper", "paper"}, {"lammps", "lammps"}});
  const bool lammps = preset == "lammps";
  c.lever_arm = contact.choice<LeverArm>("lever_arm", lammps ? LeverArm::Radius : LeverArm::HalfDistance,
                                         {{"half_distance", LeverArm::HalfDistance}, {"radius", LeverArm::Radius}});
  c.history_update =
      contact.choice<HistoryUpdate>("history_update", lammps ? HistoryUpdate::Lammps : HistoryUpdate::Paper,
                                    {{"paper", HistoryUpdate::Paper}, {"lammps", HistoryUpdate::Lammps}});
  c.truncate_history = contact.boolean("truncate_history", true);
}

void read_base_and_pile(Scene& s, TableReader& base, TableReader& pile) {
  BaseSettings& b = s.base;
  b.kind = base.choice<BaseKind>("kind", s.dimension == 3 ? BaseKind::RandomPacking : BaseKind::Row,
                                 {{"random_packing", BaseKind::RandomPacking},
                                  {"row", BaseKind::Row},
                                  {"ordered_monolayer", BaseKind::Row},
                                  {"disordered_monolayer", BaseKind::DisorderedMonolayer},
                                  {"flat_wall", BaseKind::FlatWall}});
  PileSettings& p = s.pile;
  p.diameter = pile.number_in("diameter", 1.0, 0.0, 1e3, true);
  b.diameter = base.number_in("diameter", s.dimension == 2 && b.kind == BaseKind::Row ? 2.0 * p.diameter : p.diameter,
                              0.0, 1e3, true);
  b.thickness = base.number_in("thickness", 1.2, 0.0, 10.0, true);
  b.coverage = base.number_in("coverage", 0.5, 0.05, s.dimension == 3 ? 0.54 : 0.74);
  b.settle_steps = base.integer_in("settle_steps", 400000, 1000, INT64_MAX / 2);

  p.length = pile.number_in("length", s.dimension == 3 ? 20.0 : 100.0, 1.0, 1e6);
  p.width = s.dimension == 3 ? pile.number_in("width", 10.0, 1.0, 1e6) : 1.0;
  if (s.dimension == 2 && pile.has("width"))
    pile.fail("width", "a 2D pile has no width (y is not a direction of motion)");
  const bool has_height = pile.has("height"), has_grains = pile.has("grains");
  if (has_height == has_grains)
    pile.fail(has_height ? "grains" : "height", "give exactly one of pile.height (H) and pile.grains (N)");
  if (has_height) p.height = pile.number_in("height", 0.0, 0.0, 1e5, true);
  if (has_grains) p.grains = pile.integer_in("grains", 0, 1, 2000000000);
  p.lattice =
      pile.choice<PileLattice>("lattice", s.dimension == 3 ? PileLattice::SimpleCubic : PileLattice::Triangular,
                               {{"simple_cubic", PileLattice::SimpleCubic}, {"triangular", PileLattice::Triangular}});
  if (s.dimension == 3 && p.lattice == PileLattice::Triangular)
    pile.fail("lattice", "the triangular lattice is for 2D piles; 3D piles use simple_cubic");
  if (s.dimension == 2 && p.lattice == PileLattice::SimpleCubic)
    pile.fail("lattice", "a 2D pile uses the triangular lattice");
  p.spacing = pile.number_in("spacing", 1.02, 1.0, 3.0);
  p.occupancy = pile.number_in("occupancy", s.dimension == 3 ? 0.8 : 1.0, 0.05, 1.0);
  p.velocity_spread = pile.number_in("velocity_spread", 0.0, 0.0, 100.0);
  if (p.count(s.dimension) < 1) pile.fail("height", "the pile holds no grain");
}

// [[tilt]] segments; their readers stay alive for the duration checks and the unknown-key check.
std::vector<TableReader> read_tilt(Scene& s, TableReader& top, const toml::table& root,
                                   const std::set<std::string>& overridden) {
  const std::string& path = s.path;
  std::vector<TableReader> segments;
  if (const toml::node* t = root.get("tilt")) {
    top.mark_used("tilt");
    const toml::array* a = t->as_array();
    if (!a || !a->is_array_of_tables()) top.fail("tilt", "expected segments [[tilt]] (an array of tables)");
    for (size_t k = 0; k < a->size(); ++k) {
      const toml::table* seg = a->get(k)->as_table();
      const long line = static_cast<long>(seg->source().begin.line);
      segments.emplace_back(path, seg, "tilt[" + std::to_string(k + 1) + "]", line, &s.key_lines, &overridden);
      TableReader& r = segments.back();
      TiltSegment g;
      g.line = line;
      const bool ramp = r.has("ramp_to"), scan = r.has("scan");
      if (ramp && scan) r.fail("scan", "a segment is a hold, a ramp (ramp_to) or a scan, not several");
      using Until = TiltSegment::Until;
      const std::vector<std::pair<std::string, Until>> untils = {{"time", Until::Time},
                                                                 {"steady", Until::Steady},
                                                                 {"stopped", Until::Stopped},
                                                                 {"flowing", Until::Flowing},
                                                                 {"settled", Until::Settled}};
      if (scan) {
        g.kind = TiltSegment::Kind::Scan;
        r.choice<std::string>("scan", "down_up", {{"down_up", "down_up"}});
        g.theta = r.number_in("theta", s.theta_degrees, -90.0, 90.0);
        g.step = r.number_in("step", 0.5, 0.0, 45.0, true);
        if (!r.has("duration")) r.fail("duration", "a scan needs the time it holds each angle (duration)");
        g.duration = r.number_in("duration", 1.0, 0.0, 1e9, true);
        g.lowest = r.number_in("lowest", 0.0, -90.0, 90.0);
        g.highest = r.number_in("highest", 60.0, -90.0, 90.0);
        if (g.lowest >= g.highest) r.fail("lowest", "must be below highest");
      } else if (ramp) {
        g.kind = TiltSegment::Kind::Ramp;
        g.theta = r.number_in("ramp_to", 0.0, -90.0, 90.0);
        if (r.has("from")) g.from = r.number_in("from", 0.0, -90.0, 90.0);
        const bool has_rate = r.has("rate"), has_duration = r.has("duration");
        if (has_rate == has_duration)
          r.fail("ramp_to", "a ramp needs exactly one of duration and rate (degrees per time unit)");
        if (has_duration) g.duration = r.number_in("duration", 0.0, 0.0, 1e9);
        if (has_rate) g.rate = r.number_in("rate", 1.0, 0.0, 1e6, true);
        g.until = r.choice<Until>("until", Until::Time, {{"time", Until::Time}, {"flowing", Until::Flowing}});
      } else {
        g.kind = TiltSegment::Kind::Hold;
        g.theta = r.number_in("theta", s.theta_degrees, -90.0, 90.0);
        g.until = r.choice<Until>("until", Until::Time, untils);
        if (!r.has("duration"))
          r.fail("duration", g.until == Until::Time ? "a hold needs a duration"
                                                    : "a hold with `until` needs a duration: the longest it waits");
        g.duration = r.number_in("duration", 0.0, 0.0, 1e9, true);
      }
      g.cold_start_only = r.boolean("cold_start_only", false);
      s.tilt.push_back(g);
    }
    if (s.tilt.empty()) top.fail("tilt", "a tilt history needs at least one [[tilt]] segment");
  }

  return segments;
}

void read_steady(Scene& s, TableReader& steady) {
  SteadySettings& st = s.steady;
  st.window = steady.number_in("window", 50.0, 0.0, 1e9, true);
  st.blocks = static_cast<int>(steady.integer_in("blocks", 10, 3, 1000));
  st.significance = steady.number_in("significance", 3.0, 0.0, 100.0, true);
  st.tolerance = steady.number_in("tolerance", 0.05, 0.0, 10.0, true);
  st.stopped_ke = steady.number_in("stopped_ke", 1e-5, 0.0, 1e9, true);
  st.flowing_ke = steady.number_in("flowing_ke", 1e-3, 0.0, 1e9, true);
  if (st.flowing_ke <= st.stopped_ke) steady.fail("flowing_ke", "must be above stopped_ke");
  st.unstable_windows = static_cast<int>(steady.integer_in("unstable_windows", 3, 1, 1000));
  st.liftoff_rise = steady.number_in("liftoff_rise", 0.5, 0.0, 100.0, true);
  using W = SteadySettings::StopWhen;
  st.stop_when =
      steady.choice<W>("stop_when", W::Never,
                       {{"never", W::Never}, {"steady", W::Steady}, {"stopped", W::Stopped}, {"settled", W::Settled}});
  st.sample_time = steady.number_in("sample_time", 0.0, 0.0, 1e9);
}

// A hold that waits for a regime, or a scan, must last at least one judgement window.
void check_tilt_durations(const Scene& s, std::vector<TableReader>& segments) {
  for (size_t k = 0; k < s.tilt.size(); ++k) {
    const TiltSegment& g = s.tilt[k];
    if (g.cold_start_only && !s.particles.warm_start.empty()) continue;  // a warm start leaves it out
    const bool waits = g.kind == TiltSegment::Kind::Scan ||
                       (g.kind == TiltSegment::Kind::Hold && g.until != TiltSegment::Until::Time &&
                        g.until != TiltSegment::Until::Flowing);
    if (waits && g.duration < s.steady.window) {
      std::ostringstream why;
      why << "is " << g.duration << ", shorter than steady.window = " << s.steady.window
          << ": a steady or stopped pile is only recognised after a full window";
      segments[k].fail("duration", why.str());
    }
  }
}

void read_run(Scene& s, TableReader& run) {
  if (run.has("dt") && run.has("steps_per_collision"))
    run.fail("steps_per_collision", "give either dt or steps_per_collision, not both");
  s.run.dt = run.number_in("dt", 1e-4, 0.0, 1.0, true);
  if (run.has("steps_per_collision")) s.run.steps_per_collision = run.number_in("steps_per_collision", 50.0, 1.0, 1e6);
  s.run.integrator = run.choice<Integrator>("integrator", Integrator::Verlet,
                                            {{"verlet", Integrator::Verlet}, {"gear", Integrator::Gear}});
  s.run.precision =
      run.choice<Precision>("precision", Precision::Double,
                            {{"double", Precision::Double}, {"mixed", Precision::Mixed}, {"float", Precision::Float}});
  if (!kAllPrecisions && s.run.precision != Precision::Double) run.fail("precision", kPrecisionNotBuilt);
  s.run.rebuild_every = run.integer_in("rebuild_every", 0, 0, INT64_MAX / 2);
  s.run.skin_check =
      run.choice<SkinCheck>("skin_check", SkinCheck::MeanFlow,
                            {{"mean_flow", SkinCheck::MeanFlow}, {"displacement", SkinCheck::Displacement}});
  s.run.neighbor_list = run.choice<NeighborListKind>(
      "neighbor_list", NeighborListKind::Auto,
      {{"auto", NeighborListKind::Auto}, {"half", NeighborListKind::Half}, {"full", NeighborListKind::Full}});
  s.run.decomposition = run.integers("decomposition", {});
  if (!s.run.decomposition.empty()) {
    if (s.run.decomposition.size() != 2 || s.run.decomposition[0] < 1 || s.run.decomposition[1] < 1)
      run.fail("decomposition", "expected two positive integers [ranks in x, ranks in y]");
    if (s.dimension == 2 && s.run.decomposition[1] != 1)
      run.fail("decomposition", "a 2D scene has no y extent to split: use [ranks, 1]");
  }
  s.run.overlap_warning = run.number_in("overlap_warning", 0.05, 0.0, 1.0, true);
  s.run.steps = run.integer_in("steps", 1000, 0, INT64_MAX / 2);
  s.run.skin = run.number_in("skin", 0.1, 0.0, 10.0, true);
  s.run.thermo_every = run.integer_in("thermo_every", 100, 1, INT64_MAX / 2);
  s.run.inertia_factor = run.choice<double>("inertia", 0.4, {{"sphere", 0.4}, {"disc", 0.5}});
  if (s.dimension == 3 && s.run.inertia_factor != 0.4)
    run.fail("inertia", "discs are for 2D scenes; 3D grains are spheres");
  s.run.energy_budget = run.boolean("energy_budget", false);
  if (s.run.energy_budget && s.run.integrator != Integrator::Verlet)
    run.fail("energy_budget",
             "the energy budget books velocity-Verlet's steps (its drift velocity); use integrator = \"verlet\"");
  if (s.run.energy_budget && s.contact.friction() && !s.contact.truncate_history)
    run.fail("energy_budget",
             "with an untruncated u_t (contact.truncate_history = false) the capped tangential spring has no stored "
             "energy to book; the budget needs truncate_history = true");
}

void read_profiles(Scene& s, TableReader& profiles) {
  ProfileSettings& pr = s.profiles;
  pr.sample_every = profiles.integer_in("sample_every", 0, 0, INT64_MAX / 2);
  pr.bin_width = profiles.number_in("bin_width", 0.5, 0.0, 100.0, true);
  pr.window = profiles.number_in("window", 10.0, 0.0, 1e9, true);
  using Start = ProfileSettings::Start;
  pr.start = profiles.choice<Start>("start", Start::Time, {{"time", Start::Time}, {"steady", Start::Steady}});
  pr.start_time = profiles.number_in("start_time", 0.0, 0.0, 1e12);
  if (pr.start == Start::Steady && s.steady.stop_when == SteadySettings::StopWhen::Never)
    profiles.fail("start", "\"steady\" starts sampling when steady.stop_when is reached; set steady.stop_when");
  pr.stress = profiles.boolean("stress", true);
  using Method = ProfileSettings::Method;
  pr.method = profiles.choice<Method>("method", Method::Bins, {{"bins", Method::Bins}, {"gaussian", Method::Gaussian}});
  pr.gaussian_width = profiles.number_in("gaussian_width", 0.5, 0.0, 100.0, true);
  pr.z_max = profiles.number_in("z_max", 0.0, 0.0, 1e9);
  if (pr.enabled() && pr.window < pr.sample_every * s.run.dt)
    profiles.fail("window", "is shorter than one sampling interval (sample_every * run.dt)");
}

void read_output(Scene& s, TableReader& output) {
  s.output.dir = output.string("dir", "out/" + s.name);
  s.output.dump_every = output.integer_in("dump_every", 0, 0, INT64_MAX / 2);
  s.output.dump_final = output.boolean("dump_final", true);
  s.output.snapshot_every = output.integer_in("snapshot_every", 0, 0, INT64_MAX / 2);
  s.output.checkpoint_every = output.integer_in("checkpoint_every", 0, 0, INT64_MAX / 2);
  s.output.checkpoint_minutes = output.number_in("checkpoint_minutes", 15.0, 0.0, 1e6);
}

}  // namespace

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  if (!std::filesystem::is_regular_file(path)) throw SceneError(path + ": scene file not found");
  toml::table root;
  try {
    root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw SceneError(
        scene_error_text(path, static_cast<long>(e.source().begin.line), "", std::string(e.description())));
  }
  std::set<std::string> overridden;
  for (const std::string& o : overrides) overridden.insert(apply_override(path, root, o));
  Scene s;
  s.path = path;
  TableReader top(path, &root, "", 1, &s.key_lines, &overridden);
  auto sub = [&](const std::string& name) {
    const toml::node* n = root.get(name);
    if (n && !n->is_table()) top.fail(name, "expected a table [" + name + "]");
    top.mark_used(name);
    return TableReader(path, n ? n->as_table() : nullptr, name, top.line_of(name), &s.key_lines, &overridden);
  };
  s.name = top.string("name", std::filesystem::path(path).stem().string());
  s.dimension = static_cast<int>(top.integer_in("dimension", 3, 2, 3));

  TableReader particles = sub("particles");
  read_particles(s, top, particles, root, std::filesystem::path(path).parent_path());
  TableReader contact = sub("contact");
  read_contact(s, contact);
  TableReader base = sub("base");
  TableReader pile = sub("pile");
  if (s.built) read_base_and_pile(s, base, pile);
  TableReader gravity = sub("gravity");
  s.gravity = gravity.number_in("g", 1.0, 0.0, 1e6);
  s.theta_degrees = gravity.number_in("theta", 0.0, -90.0, 90.0);
  std::vector<TableReader> segments = read_tilt(s, top, root, overridden);
  TableReader steady = sub("steady");
  read_steady(s, steady);
  check_tilt_durations(s, segments);
  TableReader run = sub("run");
  read_run(s, run);
  TableReader profiles = sub("profiles");
  read_profiles(s, profiles);
  TableReader output = sub("output");
  read_output(s, output);

  for (const TableReader* t : {&particles, &base, &pile, &contact, &gravity, &steady, &profiles, &run, &output})
    t->reject_unknown_keys();
  for (const TableReader& t : segments) t.reject_unknown_keys();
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
  o << "]\nmax_initial_overlap = " << particles.max_initial_overlap
    << "\nposition_jitter = " << particles.position_jitter << "\nseed = " << particles.seed << "\n";
  if (!particles.warm_start.empty()) o << "warm_start = " << q(particles.warm_start) << "\n";
  o << "\n[contact]\n";
  o << "model = " << q(contact.model == ContactModel::L ? "L" : "H") << "\nkn = " << contact.kn
    << (std::isfinite(contact.restitution) ? "\nrestitution = " : "\ngamma_n = ")
    << (std::isfinite(contact.restitution) ? contact.restitution : contact.gamma_n)
    << (std::isfinite(contact.restitution)
            ? "  # gamma_n = " + precise_text(contact.gamma_n) + " for the lightest grains"
            : std::string())
    << "\nkt_over_kn = " << contact.kt_over_kn << "\ngamma_t_over_gamma_n = " << contact.gamma_t_over_gamma_n
    << "\nmu = " << contact.mu << "\nrotation = " << (contact.rotation ? "true" : "false")
    << "\nlever_arm = " << q(contact.lever_arm == LeverArm::Radius ? "radius" : "half_distance")
    << "\nhistory_update = " << q(contact.history_update == HistoryUpdate::Lammps ? "lammps" : "paper")
    << "\ntruncate_history = " << (contact.truncate_history ? "true" : "false") << "\n\n[gravity]\n";
  o << "g = " << gravity << "\ntheta = " << theta_degrees << "\n";
  if (built) {
    const char* kinds[] = {"random_packing", "row", "disordered_monolayer", "flat_wall"};
    o << "\n[base]\nkind = " << q(kinds[static_cast<int>(base.kind)]) << "\ndiameter = " << base.diameter
      << "\nthickness = " << base.thickness << "\ncoverage = " << base.coverage
      << "\nsettle_steps = " << base.settle_steps << "\n\n[pile]\nlength = " << pile.length << "\n";
    if (dimension == 3) o << "width = " << pile.width << "\n";
    if (pile.grains > 0)
      o << "grains = " << pile.grains << "\n";
    else
      o << "height = " << pile.height << "\n";
    o << "diameter = " << pile.diameter
      << "\nlattice = " << q(pile.lattice == PileLattice::SimpleCubic ? "simple_cubic" : "triangular")
      << "\nspacing = " << pile.spacing << "\noccupancy = " << pile.occupancy
      << "\nvelocity_spread = " << pile.velocity_spread << "\n";
  }
  const char* untils[] = {"time", "steady", "stopped", "flowing", "settled"};
  for (const TiltSegment& g : tilt) {
    o << "\n[[tilt]]\n";
    if (g.cold_start_only) o << "cold_start_only = true\n";
    switch (g.kind) {
      case TiltSegment::Kind::Hold:
        if (std::isfinite(g.theta)) o << "theta = " << g.theta << "\n";
        o << "duration = " << g.duration << "\nuntil = " << q(untils[static_cast<int>(g.until)]) << "\n";
        break;
      case TiltSegment::Kind::Ramp:
        o << "ramp_to = " << g.theta << "\n";
        if (std::isfinite(g.from)) o << "from = " << g.from << "\n";
        o << (g.rate > 0 ? "rate = " : "duration = ") << (g.rate > 0 ? g.rate : g.duration)
          << "\nuntil = " << q(untils[static_cast<int>(g.until)]) << "\n";
        break;
      case TiltSegment::Kind::Scan:
        o << "scan = \"down_up\"\n";
        if (std::isfinite(g.theta)) o << "theta = " << g.theta << "\n";
        o << "step = " << g.step << "\nduration = " << g.duration << "\nlowest = " << g.lowest
          << "\nhighest = " << g.highest << "\n";
        break;
    }
  }
  const char* stops[] = {"never", "steady", "stopped", "settled"};
  o << "\n[steady]\nwindow = " << steady.window << "\nblocks = " << steady.blocks
    << "\nsignificance = " << steady.significance << "\ntolerance = " << steady.tolerance
    << "\nstopped_ke = " << steady.stopped_ke << "\nflowing_ke = " << steady.flowing_ke
    << "\nunstable_windows = " << steady.unstable_windows << "\nliftoff_rise = " << steady.liftoff_rise
    << "\nstop_when = " << q(stops[static_cast<int>(steady.stop_when)]) << "\nsample_time = " << steady.sample_time
    << "\n\n[profiles]\n";
  o << "sample_every = " << profiles.sample_every << "\nbin_width = " << profiles.bin_width
    << "\nwindow = " << profiles.window
    << "\nstart = " << q(profiles.start == ProfileSettings::Start::Steady ? "steady" : "time")
    << "\nstart_time = " << profiles.start_time << "\nstress = " << (profiles.stress ? "true" : "false")
    << "\nmethod = " << q(profiles.method == ProfileSettings::Method::Gaussian ? "gaussian" : "bins")
    << "\ngaussian_width = " << profiles.gaussian_width << "\nz_max = " << profiles.z_max << "\n\n[run]\n";
  const char* integrators[] = {"verlet", "gear"};
  const char* lists[] = {"auto", "half", "full"};
  const char* checks[] = {"mean_flow", "displacement"};
  if (run.steps_per_collision > 0)
    o << "steps_per_collision = " << run.steps_per_collision << "  # dt = " << precise_text(run.dt);
  else
    o << "dt = " << run.dt;
  o << "\nintegrator = " << q(integrators[static_cast<int>(run.integrator)])
    << "\nprecision = " << q(precision_name(run.precision)) << "\nrebuild_every = " << run.rebuild_every
    << "\nskin_check = " << q(checks[static_cast<int>(run.skin_check)])
    << "\nneighbor_list = " << q(lists[static_cast<int>(run.neighbor_list)]);
  if (!run.decomposition.empty())
    o << "\ndecomposition = [" << run.decomposition[0] << ", " << run.decomposition[1] << "]";
  o << "\noverlap_warning = " << run.overlap_warning << "\nsteps = " << run.steps << "\nskin = " << run.skin
    << "\nthermo_every = " << run.thermo_every << "\ninertia = " << q(run.inertia_factor == 0.5 ? "disc" : "sphere")
    << "\nenergy_budget = " << (run.energy_budget ? "true" : "false") << "\n\n[output]\n";
  o << "dir = " << q(output.dir) << "\ndump_every = " << output.dump_every
    << "\ndump_final = " << (output.dump_final ? "true" : "false") << "\nsnapshot_every = " << output.snapshot_every
    << "\ncheckpoint_every = " << output.checkpoint_every << "\ncheckpoint_minutes = " << output.checkpoint_minutes
    << "\n";
  return o.str();
}

}  // namespace bagnold
