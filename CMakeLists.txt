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
# run.precision "mixed" and "float" besides double: three times the force kernels, so the longest
# part of a first build. The tests' set-up (scripts/setup.sh --tests) turns it on.
option(BAGNOLD_ALL_PRECISIONS "Compile the mixed and float precision modes" OFF)

include(GNUInstallDirs)
find_package(Kokkos 3.4 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(ZLIB REQUIRED)
enable_language(C)  # FindHDF5 test-compiles a C file
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(MPI REQUIRED COMPONENTS C)
if(BAGNOLD_NATIVE_ARCH AND NOT Kokkos_ENABLE_CUDA)
  add_compile_options(-march=native)
endif()  # src/base/Comm.cpp only: the rest of the code sees bagnold::Comm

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
  configure_file(src/engine/ForceDispatchInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/ForceLinear${space}.cpp @ONLY)
  set(FUNCTION hertz_force_kernel)
  set(LAW HertzSpringDashpot)
  configure_file(src/engine/ForceDispatchInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/ForceHertz${space}.cpp @ONLY)
  configure_file(src/engine/SimulationInstance.cpp.in ${CMAKE_BINARY_DIR}/generated/Simulation${space}.cpp @ONLY)
  list(APPEND BAGNOLD_GENERATED ${CMAKE_BINARY_DIR}/generated/ForceLinear${space}.cpp
       ${CMAKE_BINARY_DIR}/generated/ForceHertz${space}.cpp ${CMAKE_BINARY_DIR}/generated/Simulation${space}.cpp)
endforeach()

# One library per folder of src/, each linking only the folders below it:
#   base -> scene -> io -> analysis -> engine -> run -> commands
# (tests/test_layers.sh checks that no file includes a folder above its own). The host-only
# folders have no Kokkos, and in a CUDA build are compiled by the host compiler (nvcc cannot
# digest toml++); engine and run are Kokkos code.
set(BAGNOLD_VERSION_CPP ${CMAKE_BINARY_DIR}/generated/base/Version.cpp)
add_custom_target(bagnold_version_file
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${BAGNOLD_VERSION_CPP}
          -DVERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/WriteVersion.cmake
  BYPRODUCTS ${BAGNOLD_VERSION_CPP} COMMENT "bagnold version and commit")
add_library(bagnold_base STATIC src/base/Comm.cpp ${BAGNOLD_VERSION_CPP})
add_dependencies(bagnold_base bagnold_version_file)
target_include_directories(bagnold_base PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/src> $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/bagnold>)
target_link_libraries(bagnold_base PUBLIC MPI::MPI_C)
target_compile_definitions(bagnold_base PUBLIC BAGNOLD_ALL_PRECISIONS=$<BOOL:${BAGNOLD_ALL_PRECISIONS}>)

add_library(bagnold_scene STATIC src/scene/Scene.cpp src/scene/BuiltScene.cpp)
target_link_libraries(bagnold_scene PUBLIC bagnold_base PRIVATE tomlplusplus::tomlplusplus)

add_library(bagnold_io STATIC src/io/Checkpoint.cpp src/io/Hdf5.cpp src/io/RunFile.cpp src/io/ProfileWindow.cpp
                               src/io/LammpsData.cpp)
target_include_directories(bagnold_io SYSTEM PUBLIC ${HDF5_INCLUDE_DIRS})
target_link_libraries(bagnold_io PUBLIC bagnold_scene ZLIB::ZLIB ${HDF5_C_LIBRARIES})

add_library(bagnold_analysis STATIC src/analysis/Fits.cpp src/analysis/Analysis.cpp src/analysis/FlowRegime.cpp
                                     src/analysis/EnergyBalance.cpp src/analysis/Gnuplot.cpp)
target_link_libraries(bagnold_analysis PUBLIC bagnold_io Eigen3::Eigen)

add_library(bagnold_engine STATIC src/engine/MemoryTracker.cpp src/engine/Phases.cpp ${BAGNOLD_GENERATED})
target_link_libraries(bagnold_engine PUBLIC bagnold_analysis Kokkos::kokkos)

add_library(bagnold_run STATIC src/run/BackendChoice.cpp src/run/Driver.cpp src/run/Run.cpp src/run/Summary.cpp src/run/TiltSchedule.cpp)
target_link_libraries(bagnold_run PUBLIC bagnold_engine PRIVATE nlohmann_json::nlohmann_json)

add_library(bagnold_commands STATIC src/commands/SweepCommand.cpp src/commands/AnalyzeCommand.cpp
                                     src/commands/CompareCommand.cpp src/commands/LammpsCompare.cpp
                                     src/commands/JudgeCommand.cpp)
target_link_libraries(bagnold_commands PUBLIC bagnold_run PRIVATE tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

set(BAGNOLD_HOST_ONLY bagnold_base bagnold_scene bagnold_io bagnold_analysis bagnold_commands)
set(BAGNOLD_LIBRARIES ${BAGNOLD_HOST_ONLY} bagnold_engine bagnold_run)
if(Kokkos_ENABLE_CUDA)
  foreach(target IN LISTS BAGNOLD_HOST_ONLY)
    target_compile_options(${target} PRIVATE --host-only)
  endforeach()
  # host-side files of the run library: plain C++ (nlohmann-json needs no nvcc)
  set_source_files_properties(src/run/Summary.cpp src/run/BackendChoice.cpp PROPERTIES COMPILE_OPTIONS --host-only)
endif()
foreach(target IN LISTS BAGNOLD_LIBRARIES)
  target_compile_options(${target} PRIVATE $<$<AND:$<CXX_COMPILER_ID:GNU>,$<NOT:$<BOOL:${Kokkos_ENABLE_CUDA}>>>:-Wall -Wextra>)
endforeach()
# Everything a program built on bagnold links: tests, benchmarks, the executable.
add_library(bagnold_core INTERFACE)
target_link_libraries(bagnold_core INTERFACE bagnold_commands)

add_executable(bagnold src/commands/main.cpp)
target_link_libraries(bagnold PRIVATE bagnold_core CLI11::CLI11)
target_compile_definitions(bagnold PRIVATE BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# ---------------------------------------------------------------- install and export
# PREFIX/bin/bagnold; PREFIX/lib: the libraries; PREFIX/include/bagnold: the headers, as the
# sources include them ("run/Driver.hpp", "kernels/Vec3.hpp"); PREFIX/share/bagnold: the scenes
# (inputs/) and LAMMPS's reference output (reference/); PREFIX/lib/cmake/bagnold: the package,
# so that find_package(bagnold) gives bagnold::core (every library) and bagnold::bagnold.
include(CMakePackageConfigHelpers)
set_target_properties(bagnold_core PROPERTIES EXPORT_NAME core)
install(TARGETS bagnold EXPORT bagnoldTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS ${BAGNOLD_LIBRARIES} bagnold_core EXPORT bagnoldTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY src/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/bagnold FILES_MATCHING PATTERN "*.hpp" PATTERN "*.inl")
install(DIRECTORY kernels DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/bagnold FILES_MATCHING PATTERN "*.hpp")
install(DIRECTORY inputs DESTINATION ${CMAKE_INSTALL_DATADIR}/bagnold)
install(DIRECTORY tests/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/bagnold/reference)
set(BAGNOLD_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/bagnold)
install(EXPORT bagnoldTargets NAMESPACE bagnold:: DESTINATION ${BAGNOLD_CMAKE_DIR})
configure_package_config_file(cmake/bagnoldConfig.cmake.in ${CMAKE_BINARY_DIR}/bagnoldConfig.cmake
                              INSTALL_DESTINATION ${BAGNOLD_CMAKE_DIR} PATH_VARS CMAKE_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/bagnoldConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/bagnoldConfig.cmake ${CMAKE_BINARY_DIR}/bagnoldConfigVersion.cmake
        DESTINATION ${BAGNOLD_CMAKE_DIR})

if(BAGNOLD_ENABLE_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(BAGNOLD_ENABLE_PERF)
  add_subdirectory(perf)
endif()
