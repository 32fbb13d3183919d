#include "commands/SweepCommand.hpp"

#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "base/AtomicFile.hpp"
#include "io/Checkpoint.hpp"
#include "run/Summary.hpp"
#include "scene/Scene.hpp"

namespace bagnold {

namespace {

namespace fs = std::filesystem;

// A mistake in the command line: exit code 2, nothing written.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct VariedKey {
  std::string key;                  // full dotted name: gravity.theta
  std::vector<std::string> values;  // TOML literals as given: 22, "H", [1, 2]
};

struct Case {
  std::string name;                    // theta=22_height=40
  std::vector<std::string> values;     // one per varied key
  std::vector<std::string> overrides;  // "gravity.theta=22", ...
  fs::path dir;
  enum class Status { pending, done, failed, interrupted } status = Status::pending;
  int exit_code = 0;
  int predecessor = -1;  // --chain: the case whose final state this one starts from
};

std::string trim(const std::string& s) {
  const size_t b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r\n") - b + 1);
}

bool is_bare_key_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

// Splits "v1,v2,..." at the commas outside brackets and quotes, so that arrays and strings with
// commas stay one value: theta=20,22 -> {20, 22}; x=[1,2],[3,4] -> {[1,2], [3,4]}.
std::vector<std::string> split_values(const std::string& list, const std::string& arg) {
  std::vector<std::string> values;
  std::string current;
  int depth = 0;
  char quote = 0;
  for (size_t i = 0; i < list.size(); ++i) {
    const char c = list[i];
    if (quote) {
      current += c;
      if (c == '\\' && quote == '"' && i + 1 < list.size())
        current += list[++i];
      else if (c == quote)
        quote = 0;
      continue;
    }
    if (c == '"' || c == '\'') quote = c;
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (c == ',' && depth == 0) {
      values.push_back(trim(current));
      current.clear();
      continue;
    }
    current += c;
  }
  if (quote || depth != 0) throw UsageError("--vary '" + arg + "': unbalanced quotes or brackets");
  values.push_back(trim(current));
  for (const std::string& v : values)
    if (v.empty()) throw UsageError("--vary '" + arg + "': empty value in the list");
  return values;
}

VariedKey parse_vary(const std::string& arg) {
  const size_t eq = arg.find('=');
  if (eq == std::string::npos)
    throw UsageError("--vary '" + arg + "': expected KEY=v1,v2,..., e.g. --vary gravity.theta=20,22,24");
  VariedKey v;
  v.key = trim(arg.substr(0, eq));
  bool key_ok = !v.key.empty() && v.key.front() != '.' && v.key.back() != '.' && v.key.find("..") == std::string::npos;
  for (char c : v.key) key_ok = key_ok && (is_bare_key_char(c) || c == '.');
  if (!key_ok)
    throw UsageError("--vary '" + arg + "': '" + v.key + "' is not a scene key (dotted TOML bare key: gravity.theta)");
  v.values = split_values(arg.substr(eq + 1), arg);
  std::set<std::string> seen;
  for (const std::string& value : v.values)
    if (!seen.insert(value).second) throw UsageError("--vary '" + arg + "': value " + value + " is listed twice");
  return v;
}

// A value as a person reads it: TOML string quotes dropped.
std::string display_value(const std::string& literal) {
  if (literal.size() >= 2 && (literal.front() == '"' || literal.front() == '\'') && literal.back() == literal.front())
    return literal.substr(1, literal.size() - 2);
  return literal;
}

std::string sanitize(const std::string& s) {
  std::string out;
  for (char c : s) out += (is_bare_key_char(c) || c == '.' || c == '=') ? c : '_';
  return out;
}

std::string last_component(const std::string& key) {
  const size_t dot = key.rfind('.');
  return dot == std::string::npos ? key : key.substr(dot + 1);
}

std::vector<Case> make_grid(const std::vector<VariedKey>& keys, const fs::path& cases_dir) {
  // Short names (theta=22) unless two keys end alike (base.theta, gravity.theta).
  std::map<std::string, int> ending_count;
  for (const VariedKey& k : keys) ++ending_count[last_component(k.key)];
  std::vector<Case> grid(1);
  for (const VariedKey& k : keys) {
    const std::string label = ending_count[last_component(k.key)] > 1 ? k.key : last_component(k.key);
    std::vector<Case> next;
    for (const Case& partial : grid)
      for (const std::string& value : k.values) {
        Case c = partial;
        c.name += (c.name.empty() ? "" : "_") + sanitize(label + "=" + display_value(value));
        c.values.push_back(value);
        c.overrides.push_back(k.key + "=" + value);
        next.push_back(c);
      }
    grid = std::move(next);
  }
  std::set<std::string> names;
  for (Case& c : grid) {
    if (!names.insert(c.name).second)
      throw UsageError("two cases would share the folder name '" + c.name +
                       "': make the values differ in [A-Za-z0-9._-]");
    c.dir = cases_dir / c.name;
  }
  return grid;
}

std::string lookup(const std::map<std::string, std::string>& m, const std::string& key) {
  const auto it = m.find(key);
  return it == m.end() ? "" : it->second;
}

bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end && *end == '\0';
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  AtomicFile f(path.string());
  std::fputs(text.c_str(), f.handle());
  f.commit();
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

int usable_cores() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return CPU_COUNT(&set);
  return static_cast<int>(std::thread::hardware_concurrency());
}

std::string self_executable(const char* argv0) {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n > 0) return std::string(buf, static_cast<size_t>(n));
  return argv0;
}

std::string find_on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  size_t start = 0;
  while (start <= dirs.size()) {
    size_t colon = dirs.find(':', start);
    if (colon == std::string::npos) colon = dirs.size();
    const std::string dir = dirs.substr(start, colon - start);
    const std::string candidate = (dir.empty() ? "." : dir) + "/" + program;
    if (access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return candidate;
    start = colon + 1;
  }
  return "";
}

// The signals that stop a sweep. One the sweep inherited as ignored (nohup, `&` in a script)
// stays ignored, for the sweep and its cases alike.
sigset_t stop_signals() {
  sigset_t set;
  sigemptyset(&set);
  for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
    struct sigaction current;
    if (sigaction(sig, nullptr, &current) == 0 && current.sa_handler != SIG_IGN) sigaddset(&set, sig);
  }
  return set;
}

// The cases exec /proc/self/exe itself: the very binary of the sweep, even when a rebuild has
// replaced the file meanwhile. argv[0] (and the command in log.txt) is its path.
const char* exec_path(const std::vector<std::string>& args) {
  return access("/proc/self/exe", X_OK) == 0 ? "/proc/self/exe" : args[0].c_str();
}

// fork + exec with stdout and stderr into log_fd (or inherited when -1) and stdin from /dev/null.
// The child gets back the parent's signal mask from before the sweep blocked its signals; a case
// goes in its own process group (the sweep alone receives the terminal's ^C and forwards it
// exactly once) and dies with the sweep if the sweep is killed outright.
pid_t spawn(const char* program, const std::vector<std::string>& args, int log_fd, const sigset_t& child_mask,
            bool own_group, const char* work_dir) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid != 0) {
    if (pid > 0 && own_group) setpgid(pid, pid);  // also here: a signal may be forwarded before the child runs
    return pid;
  }
  // Child: async-signal-safe calls only.
  if (own_group) setpgid(0, 0);
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != parent) _exit(128 + SIGTERM);
  const int null_fd = open("/dev/null", O_RDONLY);
  if (null_fd >= 0) dup2(null_fd, STDIN_FILENO);
  if (log_fd >= 0) {
    dup2(log_fd, STDOUT_FILENO);
    dup2(log_fd, STDERR_FILENO);
  }
  if (work_dir && chdir(work_dir) != 0) _exit(127);
  sigprocmask(SIG_SETMASK, &child_mask, nullptr);
  execv(program, argv.data());
  const char msg[] = "bagnold sweep: cannot execute the case\n";
  ssize_t ignored = write(STDERR_FILENO, msg, sizeof msg - 1);
  (void)ignored;
  _exit(127);
}

// The exit status of a child, waiting through interruptions; -1 if there is none.
int wait_for(pid_t pid) {
  int status = -1;
  while (pid > 0 && waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return pid > 0 ? status : -1;
}

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-.,/=:+") ==
                        std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// ------------------------------------------------------------------------------ phase diagram

// One plot axis: a varied key, numeric (its values) or categorical (positions 0, 1, ... with the
// values as tic labels).
struct Axis {
  int key = -1;  // index into the varied keys; -1: no key (a single row)
  bool numeric = true;
  std::map<std::string, int> position;  // categorical: value -> tic position

  bool coordinate(const std::string& value, double& out) const {
    if (key < 0) return out = 0, true;
    if (numeric) return parse_number(value, out);
    out = position.at(value);
    return true;
  }
  std::string tics() const {
    std::string t;
    for (const auto& [value, pos] : position) {
      std::string label = display_value(value);
      for (char& c : label)
        if (c == '"' || c == '\\') c = '_';
      t += (t.empty() ? "" : ", ") + ("\"" + label + "\" ") + std::to_string(pos);
    }
    return "(" + t + ")";
  }
};

Axis make_axis(const std::vector<VariedKey>& keys, int key) {
  Axis a;
  a.key = key;
  if (key < 0) return a;
  double ignored;
  for (const std::string& v : keys[key].values) a.numeric = a.numeric && parse_number(v, ignored);
  if (!a.numeric)
    for (size_t i = 0; i < keys[key].values.size(); ++i) a.position[keys[key].values[i]] = static_cast<int>(i);
  return a;
}

struct MarkerClass {
  const char* id;     // the word in the data file's third column
  const char* title;  // legend
  const char* style;  // gnuplot point style
};
// Silbert et al. 2001, Fig. 2: filled circles steady flow, open symbols no flow / unstable, x the
// hysteresis bounds theta_stop and theta_flow.
const MarkerClass marker_classes[] = {
    {"steady", "steady flow", "pt 7 ps 1.6 lc rgb \"black\""},
    {"no_flow", "no flow", "pt 6 ps 1.6 lc rgb \"black\""},
    {"unstable", "unstable", "pt 4 ps 1.6 lc rgb \"black\""},
    {"transient", "transient / undecided", "pt 7 ps 0.5 lc rgb \"gray60\""},
    {"hysteresis", "hysteresis: theta_stop, theta_flow", "pt 2 ps 1.6 lc rgb \"black\""},
};

// The phase diagram's axes: x is gravity.theta when varied (else the first key); y the next key
// that takes more than one value (a key held at one value makes a flat axis).
struct PhaseAxes {
  int x_key = 0, y_key = -1;
  Axis x, y;
  bool x_is_theta = false;
};

PhaseAxes choose_axes(const std::vector<VariedKey>& keys) {
  PhaseAxes a;
  for (size_t k = 0; k < keys.size(); ++k)
    if (keys[k].key == "gravity.theta") a.x_key = static_cast<int>(k);
  for (size_t k = 0; k < keys.size(); ++k)
    if (static_cast<int>(k) != a.x_key &&
        (a.y_key < 0 || (keys[a.y_key].values.size() == 1 && keys[k].values.size() > 1)))
      a.y_key = static_cast<int>(k);
  a.x = make_axis(keys, a.x_key);
  a.y = make_axis(keys, a.y_key);
  a.x_is_theta = keys[a.x_key].key == "gravity.theta" && a.x.numeric;
  size_t hidden_keys = 0;  // varied keys not on either axis
  for (size_t k = 0; k < keys.size(); ++k)
    hidden_keys += static_cast<int>(k) != a.x_key && static_cast<int>(k) != a.y_key && keys[k].values.size() > 1;
  if (hidden_keys)
    std::printf("note: the phase diagram shows %s against %s; cases that differ only in the other keys overlap\n",
                keys[a.x_key].key.c_str(), keys[a.y_key].key.c_str());
  return a;
}

// The points: one per finished case, classed by its regime, and a hysteretic case's theta_stop
// and theta_flow.
struct PhasePoints {
  std::string data =
      "# bagnold sweep phase diagram: x y class case (class: steady, no_flow, unstable, transient,\n"
      "# hysteresis = the theta_stop and theta_flow of a hysteretic case). Failed cases are left out.\n";
  std::set<std::string> classes;
  double x_min = INFINITY, x_max = -INFINITY, y_min = INFINITY, y_max = -INFINITY;
  void add(double px, double py, const std::string& cls, const std::string& name) {
    char buf[512];
    std::snprintf(buf, sizeof buf, "%.10g %.10g %s %s\n", px, py, cls.c_str(), name.c_str());
    data += buf;
    classes.insert(cls);
    x_min = std::min(x_min, px), x_max = std::max(x_max, px), y_min = std::min(y_min, py), y_max = std::max(y_max, py);
  }
};

PhasePoints phase_points(const PhaseAxes& axes, const std::vector<Case>& grid) {
  PhasePoints points;
  for (const Case& c : grid) {
    if (c.status != Case::Status::done) continue;
    double px, py;
    if (!axes.x.coordinate(c.values[axes.x_key], px) ||
        !axes.y.coordinate(axes.y_key < 0 ? "" : c.values[axes.y_key], py))
      continue;
    const auto summary = read_summary((c.dir / "summary.txt").string());
    const std::string regime = lookup(summary, "regime");
    const bool known = regime == "steady" || regime == "no_flow" || regime == "unstable";
    points.add(px, py, known ? regime : "transient", c.name);
    // A scan flows again one step above where it stopped at best: hysteresis is a wider gap.
    double stop, flow, step = 0;
    if (!parse_number(lookup(summary, "scan_step"), step) || !std::isfinite(step)) step = 0;
    if (parse_number(lookup(summary, "theta_stop"), stop) && parse_number(lookup(summary, "theta_flow"), flow) &&
        std::isfinite(stop) && std::isfinite(flow) && flow - stop > step + 1e-9) {
      if (axes.x_is_theta) {
        points.add(stop, py, "hysteresis", c.name);
        points.add(flow, py, "hysteresis", c.name);
      } else {
        points.add(px, py, "hysteresis", c.name);  // no theta axis to place the bounds on: mark the case
      }
    }
  }
  return points;
}

// gnuplot cannot autoscale an axis on which every point has the same value: give it a range.
std::string range_if_flat(const char* axis, double lo, double hi) {
  if (lo != hi) return "";
  const double pad = lo != 0 ? 0.1 * std::abs(lo) : 1.0;
  char buf[128];
  std::snprintf(buf, sizeof buf, "set %srange [%.10g:%.10g]\n", axis, lo - pad, hi + pad);
  return buf;
}

// The gnuplot script; empty `plot` line when there is nothing to draw.
std::string phase_script(const fs::path& out_dir, const std::vector<VariedKey>& keys, const PhaseAxes& axes,
                         const PhasePoints& points, const std::string& scene_name, bool& anything) {
  std::string gp = "# bagnold sweep phase diagram of " + scene_name + ". Re-plot: cd " +
                   shell_quote(fs::absolute(out_dir).lexically_normal().string()) +
                   " && gnuplot phase-diagram.gp\n"
                   "if (!exists(\"out\")) out = \"phase-diagram.png\"\n"
                   "set terminal pngcairo noenhanced size 900,650 font \"sans,11\"\n"
                   "set output out\n"
                   "set title \"" +
                   scene_name +
                   "\"\n"
                   "set key below center horizontal\n"
                   "set grid\n"
                   "set offsets graph 0.06, graph 0.06, graph 0.08, graph 0.08\n";
  const Axis& x = axes.x;
  const Axis& y = axes.y;
  gp += "set xlabel \"" + keys[axes.x_key].key + "\"\n";
  if (!x.numeric)
    gp += "set xtics " + x.tics() + "\nset xrange [-0.5:" + std::to_string(x.position.size() - 0.5) + "]\n";
  else
    gp += range_if_flat("x", points.x_min, points.x_max);
  if (axes.y_key < 0) {
    gp += "unset ytics\nset yrange [-1:1]\n";
  } else {
    gp += "set ylabel \"" + keys[axes.y_key].key + "\"\n";
    if (!y.numeric)
      gp += "set ytics " + y.tics() + "\nset yrange [-0.5:" + std::to_string(y.position.size() - 0.5) + "]\n";
    else
      gp += range_if_flat("y", points.y_min, points.y_max);
  }
  std::string plot;
  for (const MarkerClass& m : marker_classes) {
    if (!points.classes.count(m.id)) continue;  // gnuplot stops at a plot with no points
    plot += std::string(plot.empty() ? "plot " : ", \\\n     ") + "'phase-diagram.dat' using ((strcol(3) eq \"" + m.id +
            "\") ? $1 : NaN):2 with points " + m.style + " title \"" + m.title + "\"";
  }
  anything = !plot.empty();
  return gp + (anything ? plot + "\n" : "# no finished case to plot\n");
}

// Writes DIR/phase-diagram.{dat,gp} and runs gnuplot on them. Never fails the sweep: a missing
// gnuplot or a drawing error is a warning.
void plot_phase_diagram(const fs::path& out_dir, const std::vector<VariedKey>& keys, const std::vector<Case>& grid,
                        const std::string& scene_name, const sigset_t& child_mask) {
  const PhaseAxes axes = choose_axes(keys);
  const PhasePoints points = phase_points(axes, grid);
  bool anything = false;
  const std::string gp = phase_script(out_dir, keys, axes, points, scene_name, anything);
  write_text_atomically(out_dir / "phase-diagram.dat", points.data);
  write_text_atomically(out_dir / "phase-diagram.gp", gp);
  if (!anything) {
    std::printf("no finished case: no phase diagram drawn\n");
    return;
  }
  const std::string gnuplot = find_on_path("gnuplot");
  if (gnuplot.empty()) {
    std::fprintf(stderr,
                 "warning: gnuplot is not on PATH: no phase-diagram.png (apt-get install gnuplot-nox, then "
                 "cd %s && gnuplot phase-diagram.gp)\n",
                 out_dir.string().c_str());
    return;
  }
  // Drawn under a temporary name and renamed, like every other output.
  const std::string work_dir = out_dir.string();
  std::fflush(nullptr);
  const pid_t pid = spawn(gnuplot.c_str(), {gnuplot, "-e", "out='phase-diagram.png.tmp'", "phase-diagram.gp"}, -1,
                          child_mask, false, work_dir.c_str());
  const int status = wait_for(pid);
  std::error_code ec;
  if (pid > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0 &&
      fs::file_size(out_dir / "phase-diagram.png.tmp", ec) > 0) {
    fs::rename(out_dir / "phase-diagram.png.tmp", out_dir / "phase-diagram.png");
    std::printf("phase diagram: %s\n", (out_dir / "phase-diagram.png").string().c_str());
  } else {
    fs::remove(out_dir / "phase-diagram.png.tmp", ec);
    std::fprintf(stderr, "warning: gnuplot failed on %s\n", (out_dir / "phase-diagram.gp").string().c_str());
  }
}

void write_cases_csv(const fs::path& out_dir, const std::vector<VariedKey>& keys, const std::vector<Case>& grid) {
  const char* from_summary[] = {"regime", "steady_time", "theta_stop", "theta_flow", "final_theta"};
  std::string csv;
  for (const VariedKey& k : keys) csv += csv_cell(k.key) + ",";
  for (const char* column : from_summary) csv += std::string(column) + ",";
  csv += "status,dir\n";
  for (const Case& c : grid) {
    const auto summary = c.status == Case::Status::done ? read_summary((c.dir / "summary.txt").string())
                                                        : std::map<std::string, std::string>{};
    for (const std::string& v : c.values) csv += csv_cell(display_value(v)) + ",";
    for (const char* column : from_summary) csv += csv_cell(lookup(summary, column)) + ",";
    csv += std::string(c.status == Case::Status::done ? "done" : "failed") + "," + csv_cell("cases/" + c.name) + "\n";
  }
  write_text_atomically(out_dir / "cases.csv", csv);
}

double seconds_since(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

// One sweep: its cases, the children running them, and what the sweep has seen.
class Sweep {
 public:
  Sweep(const SweepOptions& options, const char* argv0) : o(options), argv0_(argv0) {}
  int run();

 private:
  void validate();  // throws UsageError; writes nothing
  void link_chain();
  bool find_cases_to_run();
  void estimate_cost();
  std::vector<std::string> case_arguments(Case& c, bool& resumed);
  bool startable(const Case& c);
  void start_case(Case& c);
  void finish_case(pid_t pid, int status);
  void run_cases();
  int report() const;

  const SweepOptions& o;
  const char* argv0_;
  std::vector<VariedKey> keys;
  std::vector<Case> grid;
  fs::path out_dir, cases_dir;
  std::string scene_name, exe;
  int chain_key = -1;
  int jobs = 1;
  std::vector<size_t> to_run;
  sigset_t old_mask{};              // the signal mask before the sweep blocked its signals: the children's
  std::map<pid_t, size_t> running;  // pid -> case
  std::map<pid_t, std::chrono::steady_clock::time_point> started;
  int stop_signal = 0;
  int failures = 0;
};

// Everything that can be wrong with the arguments is found before anything is written.
void Sweep::validate() {
  if (o.out_dir.empty()) throw UsageError("--out DIR is required");
  if (o.vary.empty()) throw UsageError("at least one --vary KEY=v1,v2,... is required");
  if (o.threads_per_case < 1) throw UsageError("--threads-per-case must be at least 1");
  if (o.jobs < 0) throw UsageError("--jobs must be at least 1");
  for (const std::string& arg : o.vary) {
    keys.push_back(parse_vary(arg));
    for (size_t k = 0; k + 1 < keys.size(); ++k)
      if (keys[k].key == keys.back().key) throw UsageError("--vary " + keys.back().key + " is given twice");
  }
  grid = make_grid(keys, cases_dir);
  // Each case's scene is parsed and validated here (cheap: no particles), so that a bad key or
  // value stops the sweep with its message, not every case one by one.
  for (const Case& c : grid) {
    try {
      scene_name = load_scene(o.scene_path, c.overrides).name;
    } catch (const SceneError& e) {
      throw UsageError(grid.size() > 1 ? "case " + c.name + ": " + e.what() : e.what());
    }
  }
  if (fs::exists(out_dir) && !fs::is_directory(out_dir))
    throw UsageError("--out " + o.out_dir + ": exists and is not a folder");
  if (!o.chain.empty()) {
    for (size_t k = 0; k < keys.size(); ++k)
      if (keys[k].key == o.chain) chain_key = static_cast<int>(k);
    if (chain_key < 0) throw UsageError("--chain " + o.chain + ": not one of the varied keys");
    link_chain();
  }
}

// Each case's predecessor along the chained key: the same values of the other keys, the chained
// key's previous value in the order given.
void Sweep::link_chain() {
  const std::vector<std::string>& values = keys[chain_key].values;
  for (Case& c : grid) {
    const auto at = std::find(values.begin(), values.end(), c.values[chain_key]);
    if (at == values.begin()) continue;
    for (size_t j = 0; j < grid.size(); ++j) {
      bool same = true;
      for (size_t k = 0; k < keys.size(); ++k)
        same = same &&
               (static_cast<int>(k) == chain_key ? grid[j].values[k] == *(at - 1) : grid[j].values[k] == c.values[k]);
      if (same) c.predecessor = static_cast<int>(j);
    }
  }
}

// A calibration: the set-up time and the step rate of one case's scene on this machine, with the
// case's threads. A built pile starts as a lattice that falls for several time units and runs
// faster than it will flow (a few contacts, rare rebuilds), so the rate is the marginal one of the
// second half of K steps (a restart from the first half's checkpoint), K the case's steps up to
// 60 000 (6 time units at the paper's dt).
struct Calibration {
  double setup_seconds = 0, steps_per_second = 0;
  long grains = 0;
  bool ok = false;
};

// Runs a child `bagnold ARGS...` with its output into LOG; its wall time, or a negative number.
double timed_child(const std::vector<std::string>& args, const std::string& log) {
  const int log_fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  sigset_t none;
  sigemptyset(&none);
  const auto t0 = std::chrono::steady_clock::now();
  const pid_t pid = spawn(exec_path(args), args, log_fd, none, false, nullptr);
  if (log_fd >= 0) close(log_fd);
  const int status = wait_for(pid);
  const bool ok = pid > 0 && WIFEXITED(status) && WEXITSTATUS(status) == 0;
  return ok ? std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() : -1.0;
}

Calibration calibrate(const std::string& exe, const SweepOptions& o, const Case& c, long case_steps,
                      const fs::path& dir) {
  Calibration cal;
  const long steps = std::max(200L, std::min(case_steps, 60000L));
  const long half = steps / 2;
  const std::string threads = std::to_string(o.threads_per_case), log = dir.string() + ".log";
  std::vector<std::string> first = {exe, "run", o.scene_path};
  for (const std::string& s : c.overrides) first.insert(first.end(), {"--set", s});
  first.insert(first.end(), {"--out", dir.string(), "--no-progress", "--threads", threads, "--steps",
                             std::to_string(half), "--set", "output.checkpoint_minutes=0", "--set",
                             "output.checkpoint_every=" + std::to_string(half), "--set", "output.dump_final=false"});
  const double total = timed_child(first, log);
  double wall = 0, grains = 0;
  auto summary = read_summary((dir / "summary.txt").string());
  if (total < 0 || !parse_number(lookup(summary, "wall_seconds"), wall) ||
      !parse_number(lookup(summary, "grains"), grains))
    return cal;
  cal.setup_seconds = std::max(0.0, total - wall);
  cal.grains = static_cast<long>(grains);
  const std::vector<std::string> second = {exe,         "run",   "--restart", dir.string(),         "--no-progress",
                                           "--threads", threads, "--steps",   std::to_string(steps)};
  double done = 0;
  summary = timed_child(second, log) < 0 ? std::map<std::string, std::string>{}
                                         : read_summary((dir / "summary.txt").string());
  if (!parse_number(lookup(summary, "wall_seconds"), wall) || !parse_number(lookup(summary, "steps"), done) ||
      wall <= 0)
    return cal;
  cal.steps_per_second = done / wall;
  cal.ok = true;
  return cal;
}

// Before anything runs: each case's atom-steps and wall time (set-up, then its steps at the rate
// a short calibration run measured here; the cases that differ only in angle share one), and the
// sweep's total with `jobs` cases at a time and each chained case after its predecessor.
void Sweep::estimate_cost() {
  if (to_run.empty()) return;
  char tmpl[] = "/tmp/bagnold-calibration-XXXXXX";
  const char* tmp = mkdtemp(tmpl);
  if (!tmp) return;
  std::map<std::string, Calibration> by_size;
  std::vector<double> seconds(grid.size(), 0.0);
  double atom_steps = 0;
  std::printf("estimated cost (calibrated on this machine, %d thread%s per case):\n", o.threads_per_case,
              o.threads_per_case == 1 ? "" : "s");
  for (size_t i : to_run) {
    const Case& c = grid[i];
    const Scene scene = load_scene(o.scene_path, c.overrides);
    const long steps = o.steps >= 0 ? o.steps : scene.run.steps;
    std::string size_key;  // the overrides that can change the grains or the kernel: all but the angle
    for (const std::string& ov : c.overrides)
      if (ov.rfind("gravity.theta=", 0) != 0) size_key += ov + ";";
    if (!by_size.count(size_key)) by_size[size_key] = calibrate(exe, o, c, steps, fs::path(tmp) / std::to_string(i));
    const Calibration& cal = by_size[size_key];
    if (!cal.ok) {
      std::printf("  %-32s calibration failed: no estimate\n", c.name.c_str());
      continue;
    }
    seconds[i] = cal.setup_seconds + steps / cal.steps_per_second;
    atom_steps += double(steps) * cal.grains;
    std::printf("  %-32s %8ld grains  %10ld steps  %9.3g atom-steps  %s\n", c.name.c_str(), cal.grains, steps,
                double(steps) * cal.grains, format_duration(seconds[i]).c_str());
  }
  std::error_code ec;
  fs::remove_all(tmp, ec);
  // the schedule: each case on the first free slot, after its predecessor
  std::vector<double> slot_free(std::max(1, jobs), 0.0), end(grid.size(), 0.0);
  double total = 0;
  for (size_t i : to_run) {
    auto slot = std::min_element(slot_free.begin(), slot_free.end());
    const double start = std::max(*slot, grid[i].predecessor >= 0 ? end[grid[i].predecessor] : 0.0);
    *slot = end[i] = start + seconds[i];
    total = std::max(total, end[i]);
  }
  std::printf(
      "  total: %.3g atom-steps, about %s of wall time with %d case%s at a time (runs that end on their own "
      "end sooner)\n",
      atom_steps, format_duration(total).c_str(), jobs, jobs == 1 ? "" : "s");
  std::fflush(stdout);
}

// Done cases (with summary.txt) are skipped; the others run.
bool Sweep::find_cases_to_run() {
  try {
    fs::create_directories(cases_dir);
    for (size_t i = 0; i < grid.size(); ++i) {
      Case& c = grid[i];
      if (fs::is_regular_file(c.dir / "summary.txt")) {
        c.status = Case::Status::done;
        std::printf("skip %s (done)\n", c.name.c_str());
      } else {
        to_run.push_back(i);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold sweep: %s\n", e.what());
    return false;
  }
  return true;
}

// The case's command: a restart from its own checkpoint when an interrupted run left a readable
// one, else a fresh run (its folder cleared), warm-started from its predecessor with --chain.
std::vector<std::string> Sweep::case_arguments(Case& c, bool& resumed) {
  std::error_code ec;
  const fs::path checkpoint = c.dir / "checkpoint.bin";
  resumed = false;
  // (a case that failed by its own exit code, a scene error or a numerical failure, runs again
  // from the start; one killed by a signal, say an out-of-memory kill, resumes)
  std::ifstream failed(c.dir / "failed.txt");
  const std::string failure((std::istreambuf_iterator<char>(failed)), std::istreambuf_iterator<char>());
  const bool resumable = failure.empty() || failure.find("killed by signal") != std::string::npos;
  if (resumable && fs::is_regular_file(checkpoint, ec)) {
    try {
      const CheckpointReader r(checkpoint.string());
      resumed = true;
      std::printf("resume %s from its checkpoint at step %ld\n", c.name.c_str(), r.get_value<long>("sim.step"));
    } catch (const CheckpointError& e) {
      std::printf("%s: its checkpoint is unreadable (%s): the case starts again\n", c.name.c_str(), e.what());
    }
  }
  std::vector<std::string> args = {exe, "run"};
  if (resumed) {
    fs::remove(c.dir / "failed.txt", ec);  // (a signal's: the case goes on)
    args.insert(args.end(), {"--restart", c.dir.string()});
  } else {
    fs::remove_all(c.dir, ec);  // a case without summary.txt or a checkpoint starts from nothing
    fs::create_directories(c.dir, ec);
    args.push_back(o.scene_path);
    for (const std::string& s : c.overrides) args.insert(args.end(), {"--set", s});
    if (c.predecessor >= 0) args.insert(args.end(), {"--from", grid[c.predecessor].dir.string()});
    args.insert(args.end(), {"--out", c.dir.string()});
  }
  args.insert(args.end(), {"--no-progress", "--threads", std::to_string(o.threads_per_case)});
  if (o.steps >= 0) args.insert(args.end(), {"--steps", std::to_string(o.steps)});
  return args;
}

// A chained case waits for its predecessor; if that one failed, so does it.
bool Sweep::startable(const Case& c) {
  if (c.predecessor < 0) return true;
  const Case& before = grid[c.predecessor];
  return before.status == Case::Status::done || before.status == Case::Status::failed;
}

void Sweep::start_case(Case& c) {
  if (c.predecessor >= 0 && grid[c.predecessor].status == Case::Status::failed) {
    std::fprintf(stderr, "FAILED %s: the case it is chained to (%s) failed\n", c.name.c_str(),
                 grid[c.predecessor].name.c_str());
    c.status = Case::Status::failed;
    c.exit_code = -1;
    ++failures;
    return;
  }
  std::error_code ec;
  const bool retry = fs::exists(c.dir / "failed.txt", ec);
  bool resumed = false;
  const std::vector<std::string> args = case_arguments(c, resumed);
  const std::string log_path = (c.dir / "log.txt").string();
  const int log_fd = open(log_path.c_str(), O_WRONLY | O_CREAT | (resumed ? O_APPEND : O_TRUNC) | O_CLOEXEC, 0644);
  if (log_fd < 0) {
    std::fprintf(stderr, "FAILED %s: cannot create %s: %s\n", c.name.c_str(), log_path.c_str(), std::strerror(errno));
    c.status = Case::Status::failed;
    c.exit_code = -1;
    ++failures;
    return;
  }
  std::string command = "#";
  for (const std::string& a : args) command += " " + shell_quote(a);
  command += "\n";
  ssize_t ignored = write(log_fd, command.data(), command.size());  // the log says how to redo the case
  (void)ignored;
  std::fflush(nullptr);
  const pid_t pid = spawn(exec_path(args), args, log_fd, old_mask, true, nullptr);
  close(log_fd);
  if (pid < 0) {
    std::fprintf(stderr, "FAILED %s: cannot start a process: %s\n", c.name.c_str(), std::strerror(errno));
    c.status = Case::Status::failed;
    c.exit_code = -1;
    ++failures;
    return;
  }
  running[pid] = static_cast<size_t>(&c - grid.data());
  started[pid] = std::chrono::steady_clock::now();
  if (!resumed) std::printf("%s %s\n", retry ? "retry" : "run", c.name.c_str());
  std::fflush(stdout);
}

void Sweep::finish_case(pid_t pid, int status) {
  Case& c = grid[running.at(pid)];
  const double seconds = seconds_since(started.at(pid));
  running.erase(pid);
  started.erase(pid);
  const bool signalled = WIFSIGNALED(status);
  const int code = signalled ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
  std::error_code ec;
  if (code == 0 && fs::is_regular_file(c.dir / "summary.txt", ec)) {
    c.status = Case::Status::done;
    std::printf("done %s (%.1f s)\n", c.name.c_str(), seconds);
  } else if (stop_signal && (signalled || code == 128 + stop_signal)) {
    c.status = Case::Status::interrupted;  // no failed.txt: the next sweep simply reruns it
    std::printf("interrupted %s\n", c.name.c_str());
  } else {
    c.status = Case::Status::failed;
    c.exit_code = code == 0 ? 1 : code;  // exit 0 without summary.txt is a failure too
    ++failures;
    std::string why = signalled   ? "killed by signal " + std::to_string(WTERMSIG(status))
                      : code == 0 ? "exit code 0 but no summary.txt"
                                  : "exit code " + std::to_string(code);
    try {
      write_text_atomically(c.dir / "failed.txt",
                            "exit_code: " + std::to_string(c.exit_code) + "\nreason: " + why + "\n");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "bagnold sweep: %s\n", e.what());
    }
    std::printf("FAILED %s (%s, see %s)\n", c.name.c_str(), why.c_str(), (c.dir / "log.txt").string().c_str());
  }
  std::fflush(stdout);
}

// Up to `jobs` cases at once until all are done or a stop signal came (forwarded to the cases).
// The stop signals and SIGCHLD are blocked and taken with sigwaitinfo: no handler, and no window
// in which a signal arriving between two checks is missed.
void Sweep::run_cases() {
  const sigset_t stops = stop_signals();
  sigset_t waited = stops;
  sigaddset(&waited, SIGCHLD);
  sigprocmask(SIG_BLOCK, &waited, &old_mask);
  std::vector<size_t> waiting = to_run;  // in grid order; chained cases wait for their predecessor
  while (true) {
    for (size_t k = 0; k < waiting.size() && !stop_signal && running.size() < static_cast<size_t>(jobs);) {
      Case& c = grid[waiting[k]];
      if (!startable(c)) {
        ++k;
        continue;
      }
      waiting.erase(waiting.begin() + static_cast<long>(k));
      start_case(c);
    }
    if (running.empty()) break;
    siginfo_t info;
    const int sig = sigwaitinfo(&waited, &info);
    if (sig < 0) continue;  // EINTR: a signal outside the set (SIGSTOP/SIGCONT); just wait again
    if (sig == SIGCHLD) {
      int status;
      pid_t pid;
      while ((pid = waitpid(-1, &status, WNOHANG)) > 0)
        if (running.count(pid)) finish_case(pid, status);
      continue;
    }
    if (!stop_signal) std::fprintf(stderr, "bagnold sweep: %s: stopping the running cases\n", strsignal(sig));
    stop_signal = sig;
    for (const auto& [pid, index] : running)
      if (kill(-pid, sig) != 0) kill(pid, sig);  // the whole process group of the case
  }
  sigprocmask(SIG_SETMASK, &old_mask, nullptr);
}

// cases.csv and the phase diagram; the exit code.
int Sweep::report() const {
  if (stop_signal) {
    size_t done = 0;
    for (const Case& c : grid) done += c.status == Case::Status::done;
    std::fprintf(stderr, "bagnold sweep: stopped by %s; %zu of %zu cases done, the same command resumes\n",
                 strsignal(stop_signal), done, grid.size());
    return 128 + stop_signal;
  }
  try {
    write_cases_csv(out_dir, keys, grid);
    std::printf("cases: %s\n", (out_dir / "cases.csv").string().c_str());
    plot_phase_diagram(out_dir, keys, grid, scene_name, old_mask);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold sweep: %s\n", e.what());
    return 1;
  }
  if (failures) {
    std::fflush(stdout);  // this line last, also when both go to one file
    std::fprintf(stderr, "bagnold sweep: %d of %zu cases failed (see their failed.txt and log.txt)\n", failures,
                 grid.size());
    return 1;
  }
  return 0;
}

int Sweep::run() {
  out_dir = o.out_dir;
  cases_dir = out_dir / "cases";
  try {
    validate();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bagnold sweep: %s\n", e.what());
    return 2;
  }
  exe = self_executable(argv0_);
  jobs = o.jobs > 0 ? o.jobs : std::max(1, usable_cores() / o.threads_per_case);
  if (o.dry_run) {
    for (size_t i = 0; i < grid.size(); ++i)
      if (!fs::is_regular_file(grid[i].dir / "summary.txt")) to_run.push_back(i);
    estimate_cost();
    return 0;
  }
  if (!find_cases_to_run()) return 1;
  estimate_cost();
  std::printf("sweep: %zu cases, %zu to run, %d at a time, %d thread%s each\n", grid.size(), to_run.size(),
              std::min<int>(jobs, static_cast<int>(std::max<size_t>(to_run.size(), 1))), o.threads_per_case,
              o.threads_per_case == 1 ? "" : "s");
  std::fflush(stdout);
  run_cases();
  return report();
}

}  // namespace

int sweep_command(const SweepOptions& options, const char* argv0) { return Sweep(options, argv0).run(); }

}  // namespace bagnold
