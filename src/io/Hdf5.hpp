#pragma once
// Thin RAII layer over the HDF5 C API: the few things bagnold writes and reads (groups, attributes,
// 1-D and N-D double/integer datasets, strings). Host-only; every failure throws with the path.
#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace bagnold::h5 {

struct Error : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An owned hid_t, closed with the function that matches its kind.
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      close();
      id_ = o.id_;
      o.id_ = -1;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() { close(); }
  hid_t get() const { return id_; }
  operator hid_t() const { return id_; }
  bool valid() const { return id_ >= 0; }
  void close();

 private:
  hid_t id_ = -1;
};

// Files
Handle create_file(const std::string& path);  // truncates
Handle open_file(const std::string& path, bool writable);

// Groups and links
Handle create_group(hid_t parent, const std::string& name);
Handle open_group(hid_t parent, const std::string& name);
bool exists(hid_t parent, const std::string& path);  // every component of a relative path
std::vector<std::string> children(hid_t group);      // names of the links in a group, sorted
void remove(hid_t parent, const std::string& name);

// Attributes (scalars and strings) on a group or dataset
void write_attr(hid_t object, const std::string& name, double value);
void write_attr(hid_t object, const std::string& name, long value);
void write_attr(hid_t object, const std::string& name, const std::string& value);
double read_attr_double(hid_t object, const std::string& name);
long read_attr_long(hid_t object, const std::string& name);
std::string read_attr_string(hid_t object, const std::string& name);
bool has_attr(hid_t object, const std::string& name);

// Datasets: data in C order with the given shape (empty shape: 1-D of data.size())
void write(hid_t parent, const std::string& name, const std::vector<double>& data, std::vector<hsize_t> shape = {});
void write(hid_t parent, const std::string& name, const std::vector<std::int64_t>& data,
           std::vector<hsize_t> shape = {});
void write(hid_t parent, const std::string& name, const std::vector<std::int32_t>& data,
           std::vector<hsize_t> shape = {});
void write_string(hid_t parent, const std::string& name, const std::string& text);
// A contiguous dataset whose bytes are allocated now and left unwritten, for a writer outside
// HDF5 (each rank writes its rows of a snapshot with MPI-IO): its byte offset in the file.
enum class Stored { F64, I64, I32 };
std::uint64_t reserve(hid_t parent, const std::string& name, Stored type, std::vector<hsize_t> shape);

struct Doubles {
  std::vector<double> data;
  std::vector<hsize_t> shape;
};
Doubles read_doubles(hid_t parent, const std::string& name);  // any numeric type, converted
std::vector<std::int64_t> read_int64(hid_t parent, const std::string& name);
std::string read_string(hid_t parent, const std::string& name);

}  // namespace bagnold::h5
