#pragma once
// Fault injection for the output tests (tests/test_output_faults.sh): with BAGNOLD_FAULT=NAME:K in
// the environment the process ends at once, as a kill would (no clean-up, no flush), the K-th
// time it reaches the point NAME. Without it, a point costs one cached getenv.
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace bagnold {

inline void fault_point(const char* name) {
  static const char* spec = std::getenv("BAGNOLD_FAULT");
  if (!spec) return;
  const char* colon = std::strchr(spec, ':');
  const size_t length = colon ? static_cast<size_t>(colon - spec) : std::strlen(spec);
  if (length != std::strlen(name) || std::strncmp(spec, name, length) != 0) return;
  static long reached = 0;
  if (++reached == (colon ? std::atol(colon + 1) : 1)) {
    std::fprintf(stderr, "bagnold: BAGNOLD_FAULT: ending at %s (its %ld-th time)\n", name, reached);
    std::_Exit(137);
  }
}

}  // namespace bagnold
