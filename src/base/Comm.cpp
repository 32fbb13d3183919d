#include "base/Comm.hpp"
#include "base/MessageChunks.hpp"

// the C API only: the deprecated C++ bindings would need libmpi_cxx
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <cstring>
#include <stdexcept>

namespace bagnold {

namespace {
void check(int code, const char* what) {
  if (code != MPI_SUCCESS) throw std::runtime_error(std::string("MPI error in ") + what);
}
int peer(int rank) { return rank < 0 ? MPI_PROC_NULL : rank; }
}  // namespace

Comm::Comm(bool world) : mpi_(world) {
  if (!mpi_) return;
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) throw std::logic_error("Comm::world() before MPI_Init");
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

namespace {
// One value reduced over every rank (one rank: the value itself).
template <class T>
T all_reduce(bool mpi, T x, MPI_Datatype type, MPI_Op op) {
  if (!mpi) return x;
  T r{};
  check(MPI_Allreduce(&x, &r, 1, type, op, MPI_COMM_WORLD), "Allreduce");
  return r;
}
}  // namespace

double Comm::sum(double x) const { return all_reduce(mpi_, x, MPI_DOUBLE, MPI_SUM); }
long Comm::sum(long x) const { return all_reduce(mpi_, x, MPI_LONG, MPI_SUM); }
double Comm::max(double x) const { return all_reduce(mpi_, x, MPI_DOUBLE, MPI_MAX); }
long Comm::max(long x) const { return all_reduce(mpi_, x, MPI_LONG, MPI_MAX); }
int Comm::min(int x) const { return all_reduce(mpi_, x, MPI_INT, MPI_MIN); }
void Comm::sum_in_place(double* data, size_t n) const {
  if (!mpi_ || n == 0) return;
  check(MPI_Allreduce(MPI_IN_PLACE, data, static_cast<int>(n), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD), "Allreduce");
}
void Comm::sum_in_place(long* data, size_t n) const {
  if (!mpi_ || n == 0) return;
  check(MPI_Allreduce(MPI_IN_PLACE, data, static_cast<int>(n), MPI_LONG, MPI_SUM, MPI_COMM_WORLD), "Allreduce");
}
void Comm::max_in_place(double* data, size_t n) const {
  if (!mpi_ || n == 0) return;
  check(MPI_Allreduce(MPI_IN_PLACE, data, static_cast<int>(n), MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD), "Allreduce");
}

void Comm::exchange(int to, const std::vector<char>& send, int from, std::vector<char>& recv, int tag) const {
  if (!mpi_) {  // one rank: the only partner is this rank
    if (from >= 0) recv = to >= 0 ? send : std::vector<char>();
    return;
  }
  long n_send = static_cast<long>(send.size()), n_recv = 0;
  check(MPI_Sendrecv(&n_send, 1, MPI_LONG, peer(to), tag, &n_recv, 1, MPI_LONG, peer(from), tag, MPI_COMM_WORLD,
                     MPI_STATUS_IGNORE),
        "Sendrecv");
  recv.assign(from >= 0 ? static_cast<size_t>(n_recv) : 0, 0);
  check(MPI_Sendrecv(send.data(), static_cast<int>(to >= 0 ? n_send : 0), MPI_BYTE, peer(to), tag, recv.data(),
                     static_cast<int>(recv.size()), MPI_BYTE, peer(from), tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
        "Sendrecv");
}

void Comm::exchange(int to, const double* send, size_t n, int from, double* recv, size_t m, int tag) const {
  if (!mpi_) {
    if (from >= 0 && to >= 0 && m > 0) std::memcpy(recv, send, m * sizeof(double));
    return;
  }
  check(
      MPI_Sendrecv(send, static_cast<int>(to >= 0 ? n : 0), MPI_DOUBLE, peer(to), tag, recv,
                   static_cast<int>(from >= 0 ? m : 0), MPI_DOUBLE, peer(from), tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
      "Sendrecv");
}

long Comm::sum_below(long x) const {
  if (!mpi_) return 0;
  long below = 0;
  check(MPI_Exscan(&x, &below, 1, MPI_LONG, MPI_SUM, MPI_COMM_WORLD), "Exscan");
  return rank_ == 0 ? 0 : below;  // (MPI leaves rank 0's result undefined)
}

std::vector<long> Comm::all_gather(long x) const {
  std::vector<long> all(size_, x);
  if (mpi_) check(MPI_Allgather(&x, 1, MPI_LONG, all.data(), 1, MPI_LONG, MPI_COMM_WORLD), "Allgather");
  return all;
}

std::vector<std::vector<char>> Comm::all_to_all(const std::vector<std::vector<char>>& out) const {
  if (!mpi_) return {out.at(0)};
  std::vector<long> send_long(size_), recv_long(size_);
  for (int r = 0; r < size_; ++r) send_long[r] = static_cast<long>(out[r].size());
  check(MPI_Alltoall(send_long.data(), 1, MPI_LONG, recv_long.data(), 1, MPI_LONG, MPI_COMM_WORLD), "Alltoall");
  long sent = 0, received = 0;
  for (int r = 0; r < size_; ++r) sent += send_long[r], received += recv_long[r];
  const long limit = std::numeric_limits<int>::max();
  if (max(std::max(sent, received)) > limit) return all_to_all_in_chunks(*this, out, kMessageChunk);
  std::vector<int> send_counts(size_), recv_counts(size_), send_at(size_), recv_at(size_);
  std::vector<char> send;
  for (int r = 0; r < size_; ++r) {
    send_at[r] = static_cast<int>(send.size());
    send_counts[r] = static_cast<int>(out[r].size());
    send.insert(send.end(), out[r].begin(), out[r].end());
  }
  int total = 0;
  for (int r = 0; r < size_; ++r)
    recv_counts[r] = static_cast<int>(recv_long[r]), recv_at[r] = total, total += recv_counts[r];
  std::vector<char> recv(total);
  check(MPI_Alltoallv(send.data(), send_counts.data(), send_at.data(), MPI_BYTE, recv.data(), recv_counts.data(),
                      recv_at.data(), MPI_BYTE, MPI_COMM_WORLD),
        "Alltoallv");
  std::vector<std::vector<char>> in(size_);
  for (int r = 0; r < size_; ++r) in[r].assign(recv.begin() + recv_at[r], recv.begin() + recv_at[r] + recv_counts[r]);
  return in;
}

std::vector<std::vector<char>> all_to_all_in_chunks(const Comm& comm, const std::vector<std::vector<char>>& out,
                                                    size_t chunk) {
  const int size = comm.size(), rank = comm.rank();
  std::vector<std::vector<char>> in(size);
  in[rank] = out.at(rank);
  const int tag = 7203;
  for (int shift = 1; shift < size; ++shift) {  // rank + shift receives what this rank sends it
    const int to = (rank + shift) % size, from = (rank - shift + size) % size;
    long n_send = static_cast<long>(out[to].size()), n_recv = 0;
    check(
        MPI_Sendrecv(&n_send, 1, MPI_LONG, to, tag, &n_recv, 1, MPI_LONG, from, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
        "Sendrecv");
    in[from].resize(static_cast<size_t>(n_recv));
    // as many messages each way as that way's bytes need, so both ends count them alike
    const long step = static_cast<long>(chunk);
    std::vector<MPI_Request> requests;
    for (long at = 0; at < n_recv; at += step) {
      requests.emplace_back();
      check(MPI_Irecv(in[from].data() + at, static_cast<int>(std::min(step, n_recv - at)), MPI_BYTE, from, tag,
                      MPI_COMM_WORLD, &requests.back()),
            "Irecv");
    }
    for (long at = 0; at < n_send; at += step) {
      requests.emplace_back();
      check(MPI_Isend(out[to].data() + at, static_cast<int>(std::min(step, n_send - at)), MPI_BYTE, to, tag,
                      MPI_COMM_WORLD, &requests.back()),
            "Isend");
    }
    check(MPI_Waitall(static_cast<int>(requests.size()), requests.data(), MPI_STATUSES_IGNORE), "Waitall");
  }
  return in;
}

std::vector<char> gather_in_chunks(const Comm& comm, const std::vector<char>& bytes, size_t chunk) {
  if (comm.size() == 1) return bytes;
  const long n = static_cast<long>(bytes.size());
  std::vector<long> counts(comm.size());
  check(MPI_Gather(&n, 1, MPI_LONG, counts.data(), 1, MPI_LONG, 0, MPI_COMM_WORLD), "Gather");
  const int tag = 7201;
  if (!comm.is_root()) {
    for (long at = 0; at < n; at += static_cast<long>(chunk))
      check(MPI_Send(bytes.data() + at, static_cast<int>(std::min<long>(static_cast<long>(chunk), n - at)), MPI_BYTE, 0,
                     tag, MPI_COMM_WORLD),
            "Send");
    return {};
  }
  size_t total = 0;
  for (long c : counts) total += static_cast<size_t>(c);
  std::vector<char> all(total);
  if (!bytes.empty()) std::memcpy(all.data(), bytes.data(), bytes.size());
  size_t at = bytes.size();
  for (int r = 1; r < comm.size(); ++r)  // in rank order; each rank's chunks arrive in the order sent
    for (long off = 0; off < counts[r]; off += static_cast<long>(chunk)) {
      const int m = static_cast<int>(std::min<long>(static_cast<long>(chunk), counts[r] - off));
      check(MPI_Recv(all.data() + at, m, MPI_BYTE, r, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "Recv");
      at += static_cast<size_t>(m);
    }
  return all;
}

void broadcast_in_chunks(const Comm& comm, std::vector<char>& bytes, int root, size_t chunk) {
  if (comm.size() == 1) return;
  long n = static_cast<long>(bytes.size());
  check(MPI_Bcast(&n, 1, MPI_LONG, root, MPI_COMM_WORLD), "Bcast");
  bytes.resize(static_cast<size_t>(n));
  for (long at = 0; at < n; at += static_cast<long>(chunk))
    check(MPI_Bcast(bytes.data() + at, static_cast<int>(std::min<long>(static_cast<long>(chunk), n - at)), MPI_BYTE,
                    root, MPI_COMM_WORLD),
          "Bcast");
}

std::vector<char> Comm::gather(const std::vector<char>& bytes) const {
  return gather_in_chunks(*this, bytes, kMessageChunk);
}

void Comm::broadcast(std::vector<char>& bytes, int root) const {
  broadcast_in_chunks(*this, bytes, root, kMessageChunk);
}

void Comm::broadcast(std::string& text, int root) const {
  if (!mpi_) return;
  std::vector<char> bytes(text.begin(), text.end());
  broadcast(bytes, root);
  text.assign(bytes.begin(), bytes.end());
}

std::string Comm::first_message(const std::string& mine) const {
  if (!mpi_) return mine;
  const int first = min(mine.empty() ? size_ : rank_);
  if (first == size_) return std::string();
  std::string text = mine;
  broadcast(text, first);
  return text;
}

void Comm::barrier() const {
  if (mpi_) check(MPI_Barrier(MPI_COMM_WORLD), "Barrier");
}

struct SharedFile::Handle {
  bool mpi = false;
  MPI_File file = MPI_FILE_NULL;
  std::FILE* plain = nullptr;
};

SharedFile::SharedFile(const Comm& comm, const std::string& path, Mode mode) : handle_(new Handle), path_(path) {
  handle_->mpi = comm.uses_mpi();
  if (handle_->mpi) {
    const int amode = mode == Create ? MPI_MODE_CREATE | MPI_MODE_WRONLY : MPI_MODE_WRONLY;
    const int code = MPI_File_open(MPI_COMM_WORLD, path.c_str(), amode, MPI_INFO_NULL, &handle_->file);
    if (code != MPI_SUCCESS) throw std::runtime_error(path + ": cannot open for writing (MPI-IO)");
    if (mode == Create && MPI_File_set_size(handle_->file, 0) != MPI_SUCCESS) {
      MPI_File_close(&handle_->file);
      throw std::runtime_error(path + ": cannot truncate it (MPI-IO)");
    }
  } else {
    handle_->plain = std::fopen(path.c_str(), mode == Create ? "wb" : "r+b");
    if (!handle_->plain) throw std::runtime_error(path + ": cannot open for writing");
  }
}

SharedFile::~SharedFile() {
  if (handle_->plain) std::fclose(handle_->plain);
  if (handle_->file != MPI_FILE_NULL) MPI_File_close(&handle_->file);
}

void SharedFile::write_at(std::uint64_t offset, const void* data, size_t bytes) {
  const char* p = static_cast<const char*>(data);
  if (!handle_->mpi) {
    if (std::fseek(handle_->plain, static_cast<long>(offset), SEEK_SET) != 0 ||
        std::fwrite(p, 1, bytes, handle_->plain) != bytes)
      throw std::runtime_error(path_ + ": write failed");
    return;
  }
  for (size_t at = 0; at < bytes; at += kMessageChunk) {  // int counts: in pieces
    const int n = static_cast<int>(std::min(kMessageChunk, bytes - at));
    if (MPI_File_write_at(handle_->file, static_cast<MPI_Offset>(offset + at), p + at, n, MPI_BYTE,
                          MPI_STATUS_IGNORE) != MPI_SUCCESS)
      throw std::runtime_error(path_ + ": write failed (MPI-IO)");
  }
}

void SharedFile::close() {
  if (handle_->plain) {
    const bool ok = std::fflush(handle_->plain) == 0 && !std::ferror(handle_->plain);
    std::fclose(handle_->plain);
    handle_->plain = nullptr;
    if (!ok) throw std::runtime_error(path_ + ": write failed");
  }
  if (handle_->file != MPI_FILE_NULL) check(MPI_File_close(&handle_->file), "File_close");
}

bool MpiSession::launched_by_mpirun() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_RANK", "MPI_LOCALNRANKS"})
    if (std::getenv(name) != nullptr) return true;
  return false;
}

MpiSession::MpiSession(int* argc, char*** argv) {
  if (!launched_by_mpirun()) return;
  int initialized = 0;
  MPI_Initialized(&initialized);
  if (!initialized) check(MPI_Init(argc, argv), "Init");
  active_ = true;
}

MpiSession::~MpiSession() {
  int finalized = 0;
  MPI_Finalized(&finalized);
  if (active_ && !finalized) MPI_Finalize();
}

}  // namespace bagnold
