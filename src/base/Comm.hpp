#pragma once
// The host side's view of the ranks: MPI_COMM_WORLD, or one rank without MPI at all (tests,
// tools, and `bagnold run` started without mpirun). Only src/base/Comm.cpp includes <mpi.h>, so
// device code and the CUDA compiler never see it. Every call is collective unless it says not.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace bagnold {

class Comm {
 public:
  // One rank, no MPI calls: what everything defaults to.
  static Comm self() { return Comm(false); }
  // MPI_COMM_WORLD; MPI must be initialized (see MpiSession).
  static Comm world() { return Comm(true); }

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  bool uses_mpi() const { return mpi_; }

  double sum(double x) const;
  long sum(long x) const;
  double max(double x) const;
  long max(long x) const;
  int min(int x) const;
  bool any(bool x) const { return max(static_cast<long>(x)) != 0; }
  void sum_in_place(double* data, size_t n) const;
  void sum_in_place(long* data, size_t n) const;
  void max_in_place(double* data, size_t n) const;
  // The sum of `x` over the ranks below this one (0 on the root).
  long sum_below(long x) const;
  // Every rank's `x`, in rank order, on every rank.
  std::vector<long> all_gather(long x) const;

  // Point to point: send `send` to rank `to` while receiving from rank `from` (-1: nobody).
  // Received bytes replace `recv`; its size is what the sender sent.
  void exchange(int to, const std::vector<char>& send, int from, std::vector<char>& recv, int tag) const;
  // Sends `n` doubles and receives `m` doubles (sizes known to both sides), no allocation.
  void exchange(int to, const double* send, size_t n, int from, double* recv, size_t m, int tag) const;
  // Every rank's bytes for every other rank: out[r] goes to rank r; returns what each rank sent here.
  // Sizes are 64-bit: past MPI's int counts the bytes go pairwise, in chunks (MessageChunks.hpp).
  std::vector<std::vector<char>> all_to_all(const std::vector<std::vector<char>>& out) const;
  // The ranks' bytes, concatenated in rank order, on the root (empty elsewhere).
  std::vector<char> gather(const std::vector<char>& bytes) const;
  void broadcast(std::vector<char>& bytes, int root = 0) const;
  void broadcast(std::string& text, int root = 0) const;
  // The first non-empty message in rank order, on every rank ("" when all are empty): one rank
  // finds what went wrong, every rank reports the same thing and stops together.
  std::string first_message(const std::string& mine) const;
  void barrier() const;

 private:
  explicit Comm(bool world);
  bool mpi_ = false;
  int rank_ = 0;
  int size_ = 1;
};

// One file that every rank writes a part of, at byte offsets of its own (MPI-IO; plain stdio for
// one rank without MPI). Opening and close() are collective, write_at() is not. A new file is
// made, or an existing one (`keep`) written into.
class SharedFile {
 public:
  enum Mode { Create, Keep };
  SharedFile(const Comm& comm, const std::string& path, Mode mode = Create);
  ~SharedFile();  // closes, if close() was not called (an error is on its way)
  SharedFile(const SharedFile&) = delete;
  SharedFile& operator=(const SharedFile&) = delete;
  void write_at(std::uint64_t offset, const void* data, size_t bytes);
  void close();

 private:
  struct Handle;
  std::unique_ptr<Handle> handle_;
  std::string path_;
};

// MPI_Init/MPI_Finalize for a process that was started by mpirun (or srun); a plain start stays
// MPI-free. Comm::world() is valid while one exists and active() says so.
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;
  bool active() const { return active_; }
  static bool launched_by_mpirun();
  Comm comm() const { return active_ ? Comm::world() : Comm::self(); }

 private:
  bool active_ = false;
};

// Plain bytes in and out of message buffers.
template <class T>
void append_bytes(std::vector<char>& out, const T* data, size_t n) {
  const char* p = reinterpret_cast<const char*>(data);
  out.insert(out.end(), p, p + n * sizeof(T));
}
// Appends n values read from the bytes at `at` to the vector v; returns the position after them.
template <class Vector>
const char* take_bytes(const char* at, Vector& v, size_t n) {
  using T = typename Vector::value_type;
  const size_t from = v.size();
  v.resize(from + n);
  std::memcpy(v.data() + from, at, n * sizeof(T));
  return at + n * sizeof(T);
}

}  // namespace bagnold
