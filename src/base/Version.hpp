#pragma once
// bagnold's version and the git commit it was built from (cmake/WriteVersion.cmake), as
// `bagnold --version` prints them and every run records them (summary.txt, run.h5,
// config.resolved.toml). A commit ending in "-modified" was built with uncommitted changes.
#include <string>

namespace bagnold {

extern const char* const kVersion;
extern const char* const kCommit;

inline std::string version_line() { return std::string("bagnold ") + kVersion + " (commit " + kCommit + ")"; }

}  // namespace bagnold
