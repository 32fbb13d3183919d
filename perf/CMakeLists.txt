# benchmarks
# accuracy_probe: one accuracy measurement and its cost, run over a grid by perf/accuracy_cost
add_executable(accuracy_probe accuracy_probe.cpp)
target_link_libraries(accuracy_probe PRIVATE bagnold_core)
# mpi_pingpong: this machine's MPI latency, bandwidth and allreduce time, for perf/mpi_scaling's model
add_executable(mpi_pingpong mpi_pingpong.cpp)
target_link_libraries(mpi_pingpong PRIVATE MPI::MPI_C)
