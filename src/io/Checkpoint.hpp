#pragma once
// Checkpoint files: named binary records (name, byte count, bytes) after a magic line, written
// atomically. Values are stored bit for bit, so a restart continues the exact same trajectory.
// Host-only; src/engine/CheckpointViews.hpp adds Kokkos Views.
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

namespace bagnold {

struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class CheckpointWriter {
 public:
  template <class T>
  void put(const std::string& name, const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(name, values.data(), values.size() * sizeof(T));
  }
  template <class T>
  void put_value(const std::string& name, const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    raw(name, &value, sizeof(T));
  }
  void put_string(const std::string& name, const std::string& text) { raw(name, text.data(), text.size()); }
  void put_strings(const std::string& name, const std::vector<std::string>& texts);
  void raw(const std::string& name, const void* data, size_t bytes);

  void commit(const std::string& path) const;  // path.tmp, then rename

 private:
  std::vector<char> bytes_;
};

class CheckpointReader {
 public:
  explicit CheckpointReader(const std::string& path);
  const std::string& path() const { return path_; }
  bool has(const std::string& name) const { return records_.count(name) > 0; }

  template <class T>
  std::vector<T> get(const std::string& name) const {
    const std::vector<char>& r = record(name);
    if (r.size() % sizeof(T) != 0) throw CheckpointError(path_ + ": record '" + name + "' has the wrong size");
    std::vector<T> out(r.size() / sizeof(T));
    if (!r.empty()) std::memcpy(out.data(), r.data(), r.size());
    return out;
  }
  template <class T>
  T get_value(const std::string& name) const {
    const std::vector<char>& r = record(name);
    if (r.size() != sizeof(T)) throw CheckpointError(path_ + ": record '" + name + "' has the wrong size");
    T v;
    std::memcpy(&v, r.data(), sizeof(T));
    return v;
  }
  std::string get_string(const std::string& name) const {
    const std::vector<char>& r = record(name);
    return std::string(r.begin(), r.end());
  }
  std::vector<std::string> get_strings(const std::string& name) const;

 private:
  const std::vector<char>& record(const std::string& name) const;
  std::string path_;
  std::map<std::string, std::vector<char>> records_;
};

// One list of named fields serves writing and reading: a type lists its fields once, as
//   template <class Archive> void fields(Archive& a) { a("driver.done", done); ... }
// and CheckpointSave or CheckpointLoad walks the list. Strings, lists of strings, vectors of
// plain values and plain values (bit for bit) each take their own record kind.
class CheckpointSave {
 public:
  explicit CheckpointSave(CheckpointWriter& w) : w_(w) {}
  void operator()(const std::string& name, const std::string& text) { w_.put_string(name, text); }
  void operator()(const std::string& name, const std::vector<std::string>& texts) { w_.put_strings(name, texts); }
  template <class T>
  void operator()(const std::string& name, const std::vector<T>& values) {
    w_.put(name, values);
  }
  template <class T>
  void operator()(const std::string& name, const T& value) {
    w_.put_value(name, value);
  }

 private:
  CheckpointWriter& w_;
};

class CheckpointLoad {
 public:
  explicit CheckpointLoad(const CheckpointReader& r) : r_(r) {}
  void operator()(const std::string& name, std::string& text) { text = r_.get_string(name); }
  void operator()(const std::string& name, std::vector<std::string>& texts) { texts = r_.get_strings(name); }
  template <class T>
  void operator()(const std::string& name, std::vector<T>& values) {
    values = r_.get<T>(name);
  }
  template <class T>
  void operator()(const std::string& name, T& value) {
    value = r_.get_value<T>(name);
  }

 private:
  const CheckpointReader& r_;
};

}  // namespace bagnold
