# benchmarks
# accuracy_probe: one accuracy measurement and its cost, run over a grid by perf/accuracy_cost
add_executable(accuracy_probe accuracy_probe.cpp)
target_link_libraries(accuracy_probe PRIVATE bagnold_core)
# mpi_pingpong: this machine's MPI latency, bandwidth and allreduce time, for perf/mpi_scaling's model
add_executable(mpi_pingpong mpi_pingpong.cpp)
target_link_libraries(mpi_pingpong PRIVATE MPI::MPI_C)
# device_bandwidth: copy, triad and read bandwidth of the default execution space (the GPU in a
# CUDA build), for perf/gpu's floor
add_executable(device_bandwidth device_bandwidth.cpp)
target_link_libraries(device_bandwidth PRIVATE Kokkos::kokkos)
# kernels: Google Benchmark of the neighbor build, force (half and full list) and integrate
# kernels on the LAMMPS benchmark, plus this machine's memory bandwidth and FMA rate (the floor
# that perf/cpu_vs_lammps sets bagnold against)
find_package(benchmark REQUIRED)
if(Kokkos_ENABLE_OPENMP)
  add_executable(kernels kernels.cpp)
  target_link_libraries(kernels PRIVATE bagnold_core benchmark::benchmark)
  target_compile_definitions(kernels PRIVATE BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
