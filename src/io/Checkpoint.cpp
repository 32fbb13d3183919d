#include "io/Checkpoint.hpp"

#include <zlib.h>

#include <cstdio>

#include "base/AtomicFile.hpp"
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

void CheckpointWriter::commit(const std::string& path) const {
  AtomicFile f(path);
  std::vector<char> all(kMagic, kMagic + kMagicLength);
  all.insert(all.end(), bytes_.begin(), bytes_.end());
  append(all, static_cast<std::uint32_t>(3));
  all.insert(all.end(), {'e', 'n', 'd'});  // a truncated file has no end record
  append(all, static_cast<std::uint64_t>(0));
  // in two halves, with the output tests' fault point between them (a kill in mid-write)
  const size_t half = all.size() / 2;
  if (std::fwrite(all.data(), 1, half, f.handle()) != half) throw CheckpointError(path + ": write failed");
  std::fflush(f.handle());
  fault_point("checkpoint");
  if (std::fwrite(all.data() + half, 1, all.size() - half, f.handle()) != all.size() - half)
    throw CheckpointError(path + ": write failed");
  f.commit();
}

CheckpointReader::CheckpointReader(const std::string& path) : path_(path) {
  // plain or gzip-compressed (the shipped states of inputs/states/ are .gz)
  gzFile in = gzopen(path.c_str(), "rb");
  if (!in) throw CheckpointError(path + ": cannot open the checkpoint");
  std::vector<char> all;
  char buffer[1 << 16];
  int got = 0;
  while ((got = gzread(in, buffer, sizeof buffer)) > 0) all.insert(all.end(), buffer, buffer + got);
  const bool failed = got < 0;
  gzclose(in);
  if (failed) throw CheckpointError(path + ": cannot read the checkpoint (a damaged compressed file?)");
  if (all.size() < kMagicLength || std::memcmp(all.data(), kMagic, kMagicLength) != 0)
    throw CheckpointError(path + ": not a bagnold checkpoint (no magic line)");
  size_t at = kMagicLength;
  auto take = [&](void* out, size_t n) {
    if (at + n > all.size()) throw CheckpointError(path + ": truncated checkpoint");
    std::memcpy(out, all.data() + at, n);
    at += n;
  };
  bool ended = false;
  while (at < all.size()) {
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
    std::vector<char> r(bytes);
    take(r.data(), bytes);
    records_[name] = std::move(r);
  }
  if (!ended) throw CheckpointError(path + ": truncated checkpoint (no end record)");
}

const std::vector<char>& CheckpointReader::record(const std::string& name) const {
  auto it = records_.find(name);
  if (it == records_.end()) throw CheckpointError(path_ + ": no record '" + name + "' (written by another version?)");
  return it->second;
}

std::vector<std::string> CheckpointReader::get_strings(const std::string& name) const {
  const std::vector<char>& r = record(name);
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
