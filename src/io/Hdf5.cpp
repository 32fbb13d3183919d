#include "io/Hdf5.hpp"

#include <algorithm>

namespace bagnold::h5 {

namespace {

// HDF5 prints its own error stack by default; bagnold reports through exceptions instead.
struct QuietErrors {
  QuietErrors() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};
const QuietErrors quiet_errors;

hid_t check(hid_t id, const std::string& what) {
  if (id < 0) throw Error("HDF5: cannot " + what);
  return id;
}
void check_status(herr_t status, const std::string& what) {
  if (status < 0) throw Error("HDF5: cannot " + what);
}

Handle scalar_space() { return Handle(check(H5Screate(H5S_SCALAR), "create a dataspace")); }

Handle string_type(size_t length) {
  Handle t(check(H5Tcopy(H5T_C_S1), "copy the string type"));
  check_status(H5Tset_size(t, std::max<size_t>(length, 1)), "size a string type");
  check_status(H5Tset_strpad(t, H5T_STR_NULLTERM), "pad a string type");
  return t;
}

template <class T>
void write_dataset(hid_t parent, const std::string& name, const std::vector<T>& data, std::vector<hsize_t> shape,
                   hid_t mem_type, hid_t file_type) {
  if (shape.empty()) shape = {static_cast<hsize_t>(data.size())};
  hsize_t n = 1;
  for (hsize_t s : shape) n *= s;
  if (n != data.size()) throw Error("HDF5: dataset " + name + " has a shape that does not match its data");
  Handle space(check(H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr), "create a dataspace"));
  Handle set(check(H5Dcreate2(parent, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   "create dataset " + name));
  if (n > 0) check_status(H5Dwrite(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "write dataset " + name);
}

}  // namespace

void Handle::close() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE: H5Fclose(id_); break;
    case H5I_GROUP: H5Gclose(id_); break;
    case H5I_DATASET: H5Dclose(id_); break;
    case H5I_DATASPACE: H5Sclose(id_); break;
    case H5I_DATATYPE: H5Tclose(id_); break;
    case H5I_ATTR: H5Aclose(id_); break;
    case H5I_GENPROP_LST: H5Pclose(id_); break;
    default: break;
  }
  id_ = -1;
}

Handle create_file(const std::string& path) {
  return Handle(check(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "create " + path));
}

Handle open_file(const std::string& path, bool writable) {
  return Handle(check(H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT),
                      "open " + path + " (missing, or not an HDF5 file)"));
}

Handle create_group(hid_t parent, const std::string& name) {
  return Handle(check(H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "create group " + name));
}

Handle open_group(hid_t parent, const std::string& name) {
  return Handle(check(H5Gopen2(parent, name.c_str(), H5P_DEFAULT), "open group " + name));
}

bool exists(hid_t parent, const std::string& path) {
  size_t start = 0;
  while (start <= path.size()) {
    const size_t slash = path.find('/', start);
    const std::string prefix = path.substr(0, slash);
    if (H5Lexists(parent, prefix.c_str(), H5P_DEFAULT) <= 0) return false;
    if (slash == std::string::npos) return true;
    start = slash + 1;
  }
  return true;
}

std::vector<std::string> children(hid_t group) {
  std::vector<std::string> names;
  H5G_info_t info;
  check_status(H5Gget_info(group, &info), "list a group");
  for (hsize_t k = 0; k < info.nlinks; ++k) {
    const ssize_t len = H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, nullptr, 0, H5P_DEFAULT);
    std::string name(static_cast<size_t>(std::max<ssize_t>(len, 0)), '\0');
    H5Lget_name_by_idx(group, ".", H5_INDEX_NAME, H5_ITER_INC, k, name.data(), name.size() + 1, H5P_DEFAULT);
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

void remove(hid_t parent, const std::string& name) {
  check_status(H5Ldelete(parent, name.c_str(), H5P_DEFAULT), "remove " + name);
}

void write_attr(hid_t object, const std::string& name, double value) {
  Handle space = scalar_space();
  Handle a(check(H5Acreate2(object, name.c_str(), H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT),
                 "create attribute " + name));
  check_status(H5Awrite(a, H5T_NATIVE_DOUBLE, &value), "write attribute " + name);
}

void write_attr(hid_t object, const std::string& name, long value) {
  Handle space = scalar_space();
  const std::int64_t v = value;
  Handle a(check(H5Acreate2(object, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT),
                 "create attribute " + name));
  check_status(H5Awrite(a, H5T_NATIVE_INT64, &v), "write attribute " + name);
}

void write_attr(hid_t object, const std::string& name, const std::string& value) {
  Handle space = scalar_space();
  Handle type = string_type(value.size() + 1);
  Handle a(check(H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), "create attribute " + name));
  check_status(H5Awrite(a, type, value.c_str()), "write attribute " + name);
}

bool has_attr(hid_t object, const std::string& name) { return H5Aexists(object, name.c_str()) > 0; }

double read_attr_double(hid_t object, const std::string& name) {
  Handle a(check(H5Aopen(object, name.c_str(), H5P_DEFAULT), "open attribute " + name));
  double v = 0;
  check_status(H5Aread(a, H5T_NATIVE_DOUBLE, &v), "read attribute " + name);
  return v;
}

long read_attr_long(hid_t object, const std::string& name) {
  Handle a(check(H5Aopen(object, name.c_str(), H5P_DEFAULT), "open attribute " + name));
  std::int64_t v = 0;
  check_status(H5Aread(a, H5T_NATIVE_INT64, &v), "read attribute " + name);
  return static_cast<long>(v);
}

std::string read_attr_string(hid_t object, const std::string& name) {
  Handle a(check(H5Aopen(object, name.c_str(), H5P_DEFAULT), "open attribute " + name));
  Handle type(check(H5Aget_type(a), "type of attribute " + name));
  const size_t size = H5Tget_size(type);
  std::string s(size, '\0');
  Handle mem = string_type(size);
  check_status(H5Aread(a, mem, s.data()), "read attribute " + name);
  s.resize(s.find('\0') == std::string::npos ? s.size() : s.find('\0'));
  return s;
}

void write(hid_t parent, const std::string& name, const std::vector<double>& data, std::vector<hsize_t> shape) {
  write_dataset(parent, name, data, std::move(shape), H5T_NATIVE_DOUBLE, H5T_IEEE_F64LE);
}
void write(hid_t parent, const std::string& name, const std::vector<std::int64_t>& data, std::vector<hsize_t> shape) {
  write_dataset(parent, name, data, std::move(shape), H5T_NATIVE_INT64, H5T_STD_I64LE);
}
void write(hid_t parent, const std::string& name, const std::vector<std::int32_t>& data, std::vector<hsize_t> shape) {
  write_dataset(parent, name, data, std::move(shape), H5T_NATIVE_INT32, H5T_STD_I32LE);
}

std::uint64_t reserve(hid_t parent, const std::string& name, Stored type, std::vector<hsize_t> shape) {
  const hid_t file_type = type == Stored::F64 ? H5T_IEEE_F64LE : type == Stored::I64 ? H5T_STD_I64LE : H5T_STD_I32LE;
  Handle space(check(H5Screate_simple(static_cast<int>(shape.size()), shape.data(), nullptr), "create a dataspace"));
  Handle properties(check(H5Pcreate(H5P_DATASET_CREATE), "create dataset properties"));
  check_status(H5Pset_layout(properties, H5D_CONTIGUOUS), "lay out dataset " + name);
  check_status(H5Pset_alloc_time(properties, H5D_ALLOC_TIME_EARLY), "allocate dataset " + name);
  check_status(H5Pset_fill_time(properties, H5D_FILL_TIME_NEVER), "leave dataset " + name + " unfilled");
  Handle set(check(H5Dcreate2(parent, name.c_str(), file_type, space, H5P_DEFAULT, properties, H5P_DEFAULT),
                   "create dataset " + name));
  const haddr_t at = H5Dget_offset(set);
  if (at == HADDR_UNDEF) throw Error("HDF5: dataset " + name + " has no place in its file");
  return static_cast<std::uint64_t>(at);
}

void write_string(hid_t parent, const std::string& name, const std::string& text) {
  Handle space = scalar_space();
  Handle type = string_type(text.size() + 1);
  Handle set(check(H5Dcreate2(parent, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                   "create dataset " + name));
  check_status(H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, text.c_str()), "write dataset " + name);
}

namespace {
template <class T>
std::vector<T> read_numbers(hid_t parent, const std::string& name, hid_t mem_type, std::vector<hsize_t>* shape_out) {
  Handle set(check(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), "open dataset " + name));
  Handle space(check(H5Dget_space(set), "get the dataspace of " + name));
  const int rank = H5Sget_simple_extent_ndims(space);
  std::vector<hsize_t> shape(static_cast<size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space, shape.data(), nullptr);
  hsize_t n = 1;
  for (hsize_t s : shape) n *= s;
  std::vector<T> data(n);
  if (n > 0) check_status(H5Dread(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()), "read dataset " + name);
  if (shape_out) *shape_out = shape;
  return data;
}
}  // namespace

Doubles read_doubles(hid_t parent, const std::string& name) {
  Doubles d;
  d.data = read_numbers<double>(parent, name, H5T_NATIVE_DOUBLE, &d.shape);
  return d;
}

std::vector<std::int64_t> read_int64(hid_t parent, const std::string& name) {
  return read_numbers<std::int64_t>(parent, name, H5T_NATIVE_INT64, nullptr);
}

std::string read_string(hid_t parent, const std::string& name) {
  Handle set(check(H5Dopen2(parent, name.c_str(), H5P_DEFAULT), "open dataset " + name));
  Handle type(check(H5Dget_type(set), "type of dataset " + name));
  const size_t size = H5Tget_size(type);
  std::string s(size, '\0');
  Handle mem = string_type(size);
  check_status(H5Dread(set, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data()), "read dataset " + name);
  s.resize(s.find('\0') == std::string::npos ? s.size() : s.find('\0'));
  return s;
}

}  // namespace bagnold::h5
