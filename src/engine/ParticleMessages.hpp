#pragma once
// HostParticles as bytes, for gathering output on the root rank and for handing every rank the
// same starting state.
#include <cstring>
#include <vector>

#include "base/Comm.hpp"
#include "scene/InitialState.hpp"

namespace bagnold {

inline std::vector<char> to_bytes(const HostParticles& p) {
  std::vector<char> out;
  const long n = static_cast<long>(p.size());
  append_bytes(out, &n, 1);
  append_bytes(out, &p.box, 1);
  append_bytes(out, p.x.data(), n);
  append_bytes(out, p.v.data(), n);
  append_bytes(out, p.omega.data(), n);
  append_bytes(out, p.image.data(), n);
  append_bytes(out, p.radius.data(), n);
  append_bytes(out, p.mass.data(), n);
  append_bytes(out, p.type.data(), n);
  append_bytes(out, p.gid.data(), n);
  append_bytes(out, p.frozen.data(), n);
  append_bytes(out, p.source_line.data(), n);
  return out;
}

// Appends the particles in `bytes` (one or several to_bytes() results end to end) to `p`.
inline void append_from_bytes(HostParticles& p, const std::vector<char>& bytes) {
  const char* c = bytes.data();
  const char* end = c + bytes.size();
  auto take = [&](auto& v, long n) { c = take_bytes(c, v, static_cast<size_t>(n)); };
  while (c < end) {
    long n = 0;
    std::memcpy(&n, c, sizeof n);
    c += sizeof n;
    std::memcpy(&p.box, c, sizeof p.box);
    c += sizeof p.box;
    take(p.x, n), take(p.v, n), take(p.omega, n), take(p.image, n), take(p.radius, n), take(p.mass, n);
    take(p.type, n), take(p.gid, n), take(p.frozen, n), take(p.source_line, n);
  }
}

// Every rank's particles on the root, in rank order (the others get none).
inline HostParticles gather_particles(const Comm& comm, const HostParticles& mine) {
  if (comm.size() == 1) return mine;
  HostParticles all;
  all.box = mine.box;
  append_from_bytes(all, comm.gather(to_bytes(mine)));
  return all;
}

// The root's particles on every rank.
inline void broadcast_particles(const Comm& comm, HostParticles& p) {
  if (comm.size() == 1) return;
  std::vector<char> bytes = comm.is_root() ? to_bytes(p) : std::vector<char>();
  comm.broadcast(bytes);
  if (!comm.is_root()) {
    p = HostParticles();
    append_from_bytes(p, bytes);
  }
}

}  // namespace bagnold
