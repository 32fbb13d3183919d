cmake_minimum_required(VERSION 3.16)
project(bagnold LANGUAGES CXX VERSION 0.1.0)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(BAGNOLD_ENABLE_TESTS "Build the GoogleTest suite" ON)
option(BAGNOLD_ENABLE_PERF "Build the benchmarks in perf/" ON)
# Host code tuned for the machine that builds it (AVX-512/FMA here): bagnold is built where it
# runs. Turn off for a binary that must run on an older CPU.
option(BAGNOLD_NATIVE_ARCH "Compile host code with -march=native" ON)

find_package(Kokkos 3.4 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(ZLIB REQUIRED)
enable_language(C)  # FindHDF5 test-compiles a C file
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(MPI REQUIRED COMPONENTS C)
if(BAGNOLD_NATIVE_ARCH AND NOT Kokkos_ENABLE_CUDA)
  add_compile_options(-march=native)
endif()  # src/Comm.cpp only: the rest of the code sees bagnold::Comm

# One translation unit per (execution space, contact model) for the force kernels, and one per
# space for the simulation: the many compile-time effect combinations build in parallel.
set(BAGNOLD_SPACES)
if(Kokkos_ENABLE_SERIAL)
  list(APPEND BAGNOLD_SPACES Serial)
endif()
if(Kokkos_ENABLE_OPENMP)
  list(APPEND BAGNOLD_SPACES OpenMP)
endif()
if(Kokkos_ENABLE_CUDA)
  list(APPEND BAGNOLD_SPACES Cuda)
endif()
set(BAGNOLD_GENERATED)
foreach(space IN LISTS BAGNOLD_SPACES)
  set(SPACE "Kokkos::${space}")
  set(FUNCTION linear_force_kernel)
  set(LAW LinearSpringDashpot)
  configure_file(src/ForceDispatchInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/ForceLinear${space}.cpp @ONLY)
  set(FUNCTION hertz_force_kernel)
  set(LAW HertzSpringDashpot)
  configure_file(src/ForceDispatchInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/ForceHertz${space}.cpp @ONLY)
  configure_file(src/SimulationInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/Simulation${space}.cpp @ONLY)
  list(APPEND BAGNOLD_GENERATED ${CMAKE_BINARY_DIR}/generated/ForceLinear${space}.cpp
       ${CMAKE_BINARY_DIR}/generated/ForceHertz${space}.cpp ${CMAKE_BINARY_DIR}/generated/Simulation${space}.cpp)
endforeach()

# Host-only code (scene parsing, file formats): no Kokkos, and in a CUDA build compiled by the
# host compiler (nvcc cannot digest toml++).
add_library(bagnold_host STATIC
  src/Comm.cpp
  src/Scene.cpp
  src/LammpsData.cpp
  src/LammpsCompare.cpp
  src/CompareCommand.cpp
  src/BuiltScene.cpp
  src/FlowRegime.cpp
  src/TiltSchedule.cpp
  src/SweepCommand.cpp
  src/Hdf5.cpp
  src/Fits.cpp
  src/Analysis.cpp
  src/AnalyzeCommand.cpp
  src/Gnuplot.cpp
  src/Checkpoint.cpp
  src/ProfileWindow.cpp
  src/RunFile.cpp)
target_include_directories(bagnold_host PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/kernels)
target_include_directories(bagnold_host SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(bagnold_host PUBLIC tomlplusplus::tomlplusplus ZLIB::ZLIB ${HDF5_C_LIBRARIES} Eigen3::Eigen MPI::MPI_C)
if(Kokkos_ENABLE_CUDA)
  target_compile_options(bagnold_host PRIVATE --host-only)
endif()

add_library(bagnold_core STATIC
  src/Driver.cpp
  src/MemoryTracker.cpp
  ${BAGNOLD_GENERATED})
target_include_directories(bagnold_core PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_SOURCE_DIR}/kernels)
target_link_libraries(bagnold_core PUBLIC bagnold_host Kokkos::kokkos)
foreach(target bagnold_host bagnold_core)
  target_compile_options(${target} PRIVATE $<$<AND:$<CXX_COMPILER_ID:GNU>,$<NOT:$<BOOL:${Kokkos_ENABLE_CUDA}>>>:-Wall -Wextra>)
endforeach()

add_executable(bagnold src/main.cpp)
target_link_libraries(bagnold PRIVATE bagnold_core CLI11::CLI11)
target_compile_definitions(bagnold PRIVATE BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

if(BAGNOLD_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BAGNOLD_ENABLE_PERF)
  add_subdirectory(perf)
endif()
