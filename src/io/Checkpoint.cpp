#include "io/Checkpoint.hpp"

#include <zlib.h>

#include <cstdio>

#include "base/FaultPoint.hpp"

namespace bagnold {

namespace {
// The format's version is in the magic line; a later version still reads this one.
const char kMagic[] = "bagnold checkpoint 1\n";
const size_t kMagicLength = sizeof(kMagic) - 1;

template <class T>
void append(std::vector<char>& out, const T& value) {
  const char* p = reinterpret_cast<const char*>(&value);
  out.insert(out.end(), p, p + sizeof(T));
}
}  // namespace

void CheckpointWriter::raw(const std::string& name, const void* data, size_t bytes) {
  append(bytes_, static_cast<std::uint32_t>(name.size()));
  bytes_.insert(bytes_.end(), name.begin(), name.end());
  append(bytes_, static_cast<std::uint64_t>(bytes));
  const char* p = static_cast<const char*>(data);
  bytes_.insert(bytes_.end(), p, p + bytes);
}

void CheckpointWriter::put_strings(const std::string& name, const std::vector<std::string>& texts) {
  std::vector<char> packed;
  for (const std::string& t : texts) {
    append(packed, static_cast<std::uint64_t>(t.size()));
    packed.insert(packed.end(), t.begin(), t.end());
  }
  raw(name, packed.data(), packed.size());
}

// The file: magic line, the root's plain records, then each row record's name and size followed
// by every rank's rows in rank order, then the end record. Each rank writes its own rows; the
// root writes the rest.
void CheckpointWriter::commit(const std::string& path, const Comm& comm) const {
  const std::string tmp = path + ".tmp";
  std::vector<char> head(kMagic, kMagic + kMagicLength);
  if (comm.is_root()) head.insert(head.end(), bytes_.begin(), bytes_.end());
  std::uint64_t at = static_cast<std::uint64_t>(comm.max(static_cast<long>(head.size())));
  struct Placed {
    std::vector<char> header;
    std::uint64_t header_at, mine_at;
  };
  std::vector<Placed> placed;
  for (const Rows& r : rows_) {
    const std::vector<long> sizes = comm.all_gather(static_cast<long>(r.bytes.size()));
    std::uint64_t total = 0, below = 0;
    for (int k = 0; k < comm.size(); ++k) total += sizes[k], below += k < comm.rank() ? sizes[k] : 0;
    Placed p;
    append(p.header, static_cast<std::uint32_t>(r.name.size()));
    p.header.insert(p.header.end(), r.name.begin(), r.name.end());
    append(p.header, total);
    p.header_at = at;
    p.mine_at = at + p.header.size() + below;
    at += p.header.size() + total;
    placed.push_back(std::move(p));
  }
  std::vector<char> end_record;
  append(end_record, static_cast<std::uint32_t>(3));
  end_record.insert(end_record.end(), {'e', 'n', 'd'});  // a truncated file has no end record
  append(end_record, static_cast<std::uint64_t>(0));
  std::string error;
  try {
    SharedFile f(comm, tmp);
    if (comm.is_root()) f.write_at(0, head.data(), head.size());
    // the rows in two halves, with the output tests' fault point between them (a kill in mid-write)
    const size_t half = rows_.size() / 2;
    for (size_t k = 0; k < rows_.size(); ++k) {
      if (k == half) fault_point("checkpoint");
      f.write_at(placed[k].mine_at, rows_[k].bytes.data(), rows_[k].bytes.size());
      if (comm.is_root()) f.write_at(placed[k].header_at, placed[k].header.data(), placed[k].header.size());
    }
    if (rows_.empty()) fault_point("checkpoint");
    if (comm.is_root()) f.write_at(at, end_record.data(), end_record.size());
    f.close();
  } catch (const std::exception& e) {
    error = e.what();
  }
  error = comm.first_message(error);
  if (error.empty() && comm.is_root() && std::rename(tmp.c_str(), path.c_str()) != 0) error = path + ": rename failed";
  error = comm.first_message(error);
  if (!error.empty()) {
    if (comm.is_root()) std::remove(tmp.c_str());
    throw CheckpointError(error);
  }
}

namespace {
bool is_gzip(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  unsigned char m[2] = {0, 0};
  const bool gz = std::fread(m, 1, 2, f) == 2 && m[0] == 0x1f && m[1] == 0x8b;
  std::fclose(f);
  return gz;
}
}  // namespace

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  // the record directory: names, sizes and offsets, each record's bytes skipped
  std::uint64_t size = 0;
  std::FILE* plain = nullptr;
  if (is_gzip(path)) {
    gzFile in = gzopen(path.c_str(), "rb");
    if (!in) throw CheckpointError(path + ": cannot open the checkpoint");
    char buffer[1 << 16];
    int got = 0;
    while ((got = gzread(in, buffer, sizeof buffer)) > 0) whole_.insert(whole_.end(), buffer, buffer + got);
    const bool failed = got < 0;
    gzclose(in);
    if (failed) throw CheckpointError(path + ": cannot read the checkpoint (a damaged compressed file?)");
    size = whole_.size();
  } else {
    plain = std::fopen(path.c_str(), "rb");
    if (!plain) throw CheckpointError(path + ": cannot open the checkpoint");
    std::fseek(plain, 0, SEEK_END);
    size = static_cast<std::uint64_t>(std::ftell(plain));
  }
  std::uint64_t at = 0;
  auto take = [&](void* out, std::uint64_t n) {
    if (at + n > size) {
      if (plain) std::fclose(plain);
      throw CheckpointError(path + ": truncated checkpoint");
    }
    if (plain) {
      std::fseek(plain, static_cast<long>(at), SEEK_SET);
      if (std::fread(out, 1, n, plain) != n) {
        std::fclose(plain);
        throw CheckpointError(path + ": cannot read the checkpoint");
      }
    } else {
      std::memcpy(out, whole_.data() + at, n);
    }
    at += n;
  };
  char magic[kMagicLength];
  if (size < kMagicLength) {
    if (plain) std::fclose(plain);
    throw CheckpointError(path + ": not a bagnold checkpoint (no magic line)");
  }
  take(magic, kMagicLength);
  if (std::memcmp(magic, kMagic, kMagicLength) != 0) {
    if (plain) std::fclose(plain);
    throw CheckpointError(path + ": not a bagnold checkpoint (no magic line)");
  }
  bool ended = false;
  while (at < size) {
    std::uint32_t name_length = 0;
    take(&name_length, sizeof name_length);
    std::string name(name_length, '\0');
    take(name.data(), name_length);
    std::uint64_t bytes = 0;
    take(&bytes, sizeof bytes);
    if (name == "end") {
      ended = true;
      break;
    }
    if (at + bytes > size) {
      if (plain) std::fclose(plain);
      throw CheckpointError(path + ": truncated checkpoint");
    }
    records_[name] = Place{at, bytes};
    at += bytes;
  }
  if (plain) std::fclose(plain);
  if (!ended) throw CheckpointError(path + ": truncated checkpoint (no end record)");
}

std::vector<std::string> CheckpointReader::names() const {
  std::vector<std::string> out;
  for (const auto& [name, place] : records_) out.push_back(name);
  return out;
}

const CheckpointReader::Place& CheckpointReader::where(const std::string& name) const {
  auto it = records_.find(name);
  if (it == records_.end()) throw CheckpointError(path_ + ": no record '" + name + "' (written by another version?)");
  return it->second;
}

void CheckpointReader::read(const std::string& name, std::uint64_t from, void* out, std::uint64_t n) const {
  if (n == 0) return;
  const Place& p = where(name);
  if (!whole_.empty()) {
    std::memcpy(out, whole_.data() + p.offset + from, n);
    return;
  }
  std::FILE* f = std::fopen(path_.c_str(), "rb");
  const bool ok =
      f && std::fseek(f, static_cast<long>(p.offset + from), SEEK_SET) == 0 && std::fread(out, 1, n, f) == n;
  if (f) std::fclose(f);
  if (!ok) throw CheckpointError(path_ + ": cannot read record '" + name + "'");
}

std::vector<std::string> CheckpointReader::get_strings(const std::string& name) const {
  const std::vector<char> r = get<char>(name);
  std::vector<std::string> out;
  size_t at = 0;
  while (at < r.size()) {
    std::uint64_t n = 0;
    if (at + sizeof n > r.size()) throw CheckpointError(path_ + ": record '" + name + "' is malformed");
    std::memcpy(&n, r.data() + at, sizeof n);
    at += sizeof n;
    if (at + n > r.size()) throw CheckpointError(path_ + ": record '" + name + "' is malformed");
    out.emplace_back(r.data() + at, r.data() + at + n);
    at += n;
  }
  return out;
}

}  // namespace bagnold
