#pragma once
// Checkpoint files: named binary records (name, byte count, bytes) after a magic line, written
// atomically. Values are stored bit for bit, so a restart continues the exact same trajectory.
// Records of rows (one entry per grain) are written by every rank for its own grains, in rank
// order, into one file (MPI-IO); each rank reads back a slice of them. Host-only;
// src/engine/CheckpointViews.hpp adds Kokkos Views.
#include <cstdint>
#include <cstring>
#include <map>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "base/Comm.hpp"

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
  // A record of rows spread over the ranks: every rank puts its own (all ranks put the same
  // names in the same order); the file holds them in rank order.
  template <class T>
  void put_rows(const std::string& name, const std::vector<T>& mine) {
    static_assert(std::is_trivially_copyable_v<T>);
    const char* p = reinterpret_cast<const char*>(mine.data());
    rows_.push_back({name, std::vector<char>(p, p + mine.size() * sizeof(T))});
  }

  // Writes path.tmp, then renames it over path. Collective: the root's plain records, and every
  // rank's rows; with one rank, Comm::self().
  void commit(const std::string& path, const Comm& comm) const;

 private:
  struct Rows {
    std::string name;
    std::vector<char> bytes;
  };
  std::vector<char> bytes_;
  std::vector<Rows> rows_;
};

// Reads the record directory at once and a record's bytes when they are asked for, so a rank
// that asks for a slice of each grain record holds only that slice. A gzip-compressed file (the
// shipped states of inputs/states/) is read whole.
class CheckpointReader {
 public:
  explicit CheckpointReader(const std::string& path);
  const std::string& path() const { return path_; }
  bool has(const std::string& name) const { return records_.count(name) > 0; }
  size_t bytes(const std::string& name) const { return where(name).bytes; }
  std::vector<std::string> names() const;

  template <class T>
  std::vector<T> get(const std::string& name) const {
    const size_t n = bytes(name);
    if (n % sizeof(T) != 0) throw CheckpointError(path_ + ": record '" + name + "' has the wrong size");
    std::vector<T> out(n / sizeof(T));
    read(name, 0, out.data(), n);
    return out;
  }
  // Rows [first, first + count) of a record of `width` values per row.
  template <class T>
  std::vector<T> get_rows(const std::string& name, size_t width, size_t first, size_t count) const {
    const size_t row = width * sizeof(T);
    if (bytes(name) % row != 0 || (first + count) * row > bytes(name))
      throw CheckpointError(path_ + ": record '" + name + "' has the wrong size");
    std::vector<T> out(width * count);
    read(name, first * row, out.data(), count * row);
    return out;
  }
  template <class T>
  T get_value(const std::string& name) const {
    if (bytes(name) != sizeof(T)) throw CheckpointError(path_ + ": record '" + name + "' has the wrong size");
    T v;
    read(name, 0, &v, sizeof(T));
    return v;
  }
  std::string get_string(const std::string& name) const {
    std::string text(bytes(name), '\0');
    read(name, 0, text.data(), text.size());
    return text;
  }
  std::vector<std::string> get_strings(const std::string& name) const;

 private:
  struct Place {
    std::uint64_t offset = 0, bytes = 0;
  };
  const Place& where(const std::string& name) const;
  void read(const std::string& name, std::uint64_t from, void* out, std::uint64_t n) const;
  std::string path_;
  std::map<std::string, Place> records_;
  std::vector<char> whole_;  // a compressed file's bytes; empty for a plain file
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
