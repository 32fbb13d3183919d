// Latency and bandwidth of MPI point-to-point messages between ranks 0 and 1 (this machine's
// shared memory under mpirun -np 2), and the time of an 8-byte MPI_Allreduce: the constants of
// the communication model in docs/parallel.md. Prints one JSON object on rank 0.
#define OMPI_SKIP_MPICXX 1
#include <mpi.h>

#include <cstdio>
#include <vector>

namespace {
double ping_pong(int rank, size_t bytes, int repeats) {
  std::vector<char> buffer(bytes > 0 ? bytes : 1);
  MPI_Barrier(MPI_COMM_WORLD);
  const double t0 = MPI_Wtime();
  for (int k = 0; k < repeats; ++k) {
    if (rank == 0) {
      MPI_Send(buffer.data(), static_cast<int>(bytes), MPI_BYTE, 1, 0, MPI_COMM_WORLD);
      MPI_Recv(buffer.data(), static_cast<int>(bytes), MPI_BYTE, 1, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    } else if (rank == 1) {
      MPI_Recv(buffer.data(), static_cast<int>(bytes), MPI_BYTE, 0, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      MPI_Send(buffer.data(), static_cast<int>(bytes), MPI_BYTE, 0, 0, MPI_COMM_WORLD);
    }
  }
  return (MPI_Wtime() - t0) / (2.0 * repeats);  // one way
}
}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (size < 2) {
    if (rank == 0) std::fprintf(stderr, "mpi_pingpong: run it with mpirun -np 2\n");
    MPI_Finalize();
    return 2;
  }
  ping_pong(rank, 8, 1000);  // warm-up
  double latency = 1e30, bandwidth = 0;
  for (int trial = 0; trial < 5; ++trial) {  // best of 5: the machine is shared
    const double small = ping_pong(rank, 8, 2000);
    const double large = ping_pong(rank, 4 << 20, 20);
    latency = small < latency ? small : latency;
    const double bw = (4 << 20) / (large - small);
    bandwidth = bw > bandwidth ? bw : bandwidth;
  }
  double x = 1, y = 0, allreduce = 1e30;
  for (int trial = 0; trial < 5; ++trial) {
    MPI_Barrier(MPI_COMM_WORLD);
    const double t0 = MPI_Wtime();
    for (int k = 0; k < 2000; ++k) MPI_Allreduce(&x, &y, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
    const double t = (MPI_Wtime() - t0) / 2000;
    allreduce = t < allreduce ? t : allreduce;
  }
  if (rank == 0)
    std::printf("{\"ranks\": %d, \"latency_s\": %.4g, \"bandwidth_bytes_per_s\": %.4g, \"allreduce_s\": %.4g}\n", size,
                latency, bandwidth, allreduce);
  MPI_Finalize();
  return 0;
}
