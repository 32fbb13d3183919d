#include "run/Summary.hpp"

#include <cmath>

#include "base/AtomicFile.hpp"

namespace bagnold {

void Summary::add(const std::string& key, const char* format, double value) {
  if (!std::isfinite(value)) return add(key, "nan");
  char buf[64];
  std::snprintf(buf, sizeof buf, format, value);
  add(key, std::string(buf));
}

void Summary::write(const std::string& path) const {
  AtomicFile f(path);
  std::fputs(text_.c_str(), f.handle());
  f.commit();
}

}  // namespace bagnold
