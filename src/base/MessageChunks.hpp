#pragma once
// Comm::gather and Comm::broadcast, which call these with kMessageChunk: sizes in 64 bits and the
// bytes in messages of at most `chunk` bytes, so that neither one rank's share nor the whole
// exceeds MPI's int counts (a snapshot of about 1.7e7 grains, at 125 B each, would). Declared
// apart so that tests can choose tiny chunks.
#include <cstddef>
#include <vector>

#include "base/Comm.hpp"

namespace bagnold {

inline constexpr size_t kMessageChunk = size_t(1) << 30;

// The ranks' bytes, concatenated in rank order, on the root (empty elsewhere).
std::vector<char> gather_in_chunks(const Comm& comm, const std::vector<char>& bytes, size_t chunk);
// The root's bytes on every rank.
void broadcast_in_chunks(const Comm& comm, std::vector<char>& bytes, int root, size_t chunk);
// Comm::all_to_all's path for large messages: one pair of ranks at a time, `chunk` bytes a message.
std::vector<std::vector<char>> all_to_all_in_chunks(const Comm& comm, const std::vector<std::vector<char>>& out,
                                                    size_t chunk);

}  // namespace bagnold
