#include "run/Summary.hpp"

#include <cmath>
#include <fstream>

#include "base/AtomicFile.hpp"

namespace bagnold {

void Summary::add(const std::string& key, const char* format, double value) {
  if (!std::isfinite(value)) return add(key, "nan");
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  add(key, std::string(buf));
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

void Summary::write(const std::string& path) const {
  AtomicFile f(path);
  std::fputs(text_.c_str(), f.handle());
  f.commit();
}

}  // namespace bagnold
