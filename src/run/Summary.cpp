#include "run/Summary.hpp"

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

#include "base/AtomicFile.hpp"

namespace bagnold {

void Summary::add(const std::string& key, const char* format, double value) {
  if (!std::isfinite(value)) {
    entries_.push_back({key, "nan", Kind::Real});
    return;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  entries_.push_back({key, buf, Kind::Real});
}

std::string Summary::text() const {
  std::string t;
  for (const Entry& e : entries_) t += e.key + ": " + e.value + "\n";
  return t;
}

std::string Summary::json() const {
  nlohmann::ordered_json j = nlohmann::ordered_json::object();
  for (const Entry& e : entries_) {
    nlohmann::ordered_json v = e.value;
    if (e.kind == Kind::Integer) v = std::stol(e.value);
    if (e.kind == Kind::Real)
      v = e.value == "nan" ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(std::stod(e.value));
    const bool listed = e.key == "tilt_event";  // one or more per run: always a list
    if (!j.contains(e.key))
      j[e.key] = listed ? nlohmann::ordered_json::array({v}) : v;
    else {  // a repeated key: its values in order
      if (!j[e.key].is_array()) j[e.key] = nlohmann::ordered_json::array({j[e.key]});
      j[e.key].push_back(v);
    }
  }
  return j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) +
         "\n";  // a path in Latin-1 is no reason to lose the summary
}

std::map<std::string, std::string> read_summary(const std::string& path) {
  auto trim = [](const std::string& s) {
    const size_t a = s.find_first_not_of(" \t\r\n"), b = s.find_last_not_of(" \t\r\n");
    return a == std::string::npos ? std::string() : s.substr(a, b - a + 1);
  };
  std::map<std::string, std::string> values;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const size_t colon = line.find(':');
    if (colon != std::string::npos) values[trim(line.substr(0, colon))] = trim(line.substr(colon + 1));
  }
  return values;
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const long s = static_cast<long>(seconds + 0.5);
  char buf[32];
  std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return buf;
}

void Summary::write(const std::string& dir) const {
  AtomicFile json_file(dir + "/run-summary.json");
  std::fputs(json().c_str(), json_file.handle());
  json_file.commit();
  AtomicFile f(dir + "/summary.txt");
  std::fputs(text().c_str(), f.handle());
  f.commit();
}

}  // namespace bagnold
