#pragma once
// Write to "<path>.tmp" and rename over <path> on commit(): a reader never sees half a file,
// and an interrupted run leaves the previous version (or nothing) behind.
#include <cstdio>
#include <stdexcept>
#include <string>

namespace bagnold {

class AtomicFile {
 public:
  explicit AtomicFile(std::string path) : path_(std::move(path)), tmp_(path_ + ".tmp") {
    file_ = std::fopen(tmp_.c_str(), "w");
    if (!file_) throw std::runtime_error(tmp_ + ": cannot open for writing");
  }
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  ~AtomicFile() {
    if (file_) {
      std::fclose(file_);
      std::remove(tmp_.c_str());
    }
  }
  std::FILE* handle() { return file_; }
  void commit() {
    const bool ok = std::fflush(file_) == 0 && !std::ferror(file_);
    std::fclose(file_);
    file_ = nullptr;
    if (!ok || std::rename(tmp_.c_str(), path_.c_str()) != 0) {
      std::remove(tmp_.c_str());
      throw std::runtime_error(path_ + ": write failed");
    }
  }

 private:
  std::string path_, tmp_;
  std::FILE* file_ = nullptr;
};

}  // namespace bagnold
