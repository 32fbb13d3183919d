find_package(GTest REQUIRED)

add_executable(bagnold_tests
  main.cpp
  test_neighbors.cpp
  test_collisions.cpp
  test_incline.cpp
  test_history.cpp
  test_conservation.cpp
  test_scene_errors.cpp
  test_lammps_benchmark.cpp
  test_numerics.cpp
  test_laws.cpp
  test_scenes.cpp
  test_analysis.cpp
  test_profiles.cpp
  test_run_files.cpp
  test_hard_cases.cpp
  test_energy_budget.cpp)
target_link_libraries(bagnold_tests PRIVATE bagnold_core GTest::GTest nlohmann_json::nlohmann_json)
target_compile_definitions(bagnold_tests PRIVATE
  BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  BAGNOLD_EXECUTABLE="$<TARGET_FILE:bagnold>")
add_dependencies(bagnold_tests bagnold)

# One ctest entry per suite and backend, found in the sources (no hand-kept list): a typed suite
# (TYPED_TEST_SUITE) runs on every enabled backend, OpenMP with 1 and with 2 threads; a plain
# suite runs once. tests/check_registration.py then fails if the binary holds a test that no
# entry's filter selects.
set(BAGNOLD_TEST_ENV "OMP_PROC_BIND=false")
get_target_property(BAGNOLD_TEST_SOURCES bagnold_tests SOURCES)
set(typed_suites)
set(plain_suites)
foreach(source IN LISTS BAGNOLD_TEST_SOURCES)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${source})
  file(STRINGS ${source} lines REGEX "^(TYPED_TEST_SUITE|TEST|TEST_F)\\(")
  foreach(line IN LISTS lines)
    string(REGEX REPLACE "^([A-Z_]+)\\(([A-Za-z0-9_]+).*" "\\1;\\2" macro_and_suite "${line}")
    list(GET macro_and_suite 0 macro)
    list(GET macro_and_suite 1 suite)
    if(macro STREQUAL "TYPED_TEST_SUITE")
      list(APPEND typed_suites ${suite})
    else()
      list(APPEND plain_suites ${suite})
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES typed_suites)
list(REMOVE_DUPLICATES plain_suites)
set(BAGNOLD_BACKEND_RUNS)
if(Kokkos_ENABLE_SERIAL)
  list(APPEND BAGNOLD_BACKEND_RUNS "serial:Serial:1")
endif()
if(Kokkos_ENABLE_OPENMP)
  list(APPEND BAGNOLD_BACKEND_RUNS "openmp_1_threads:OpenMP:1" "openmp_2_threads:OpenMP:2")
endif()
if(Kokkos_ENABLE_CUDA)
  list(APPEND BAGNOLD_BACKEND_RUNS "cuda:Cuda:1")
endif()
set(filters)
foreach(suite IN LISTS plain_suites)
  add_test(NAME ${suite} COMMAND bagnold_tests --gtest_filter=${suite}.*)
  set_tests_properties(${suite} PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=1")
  list(APPEND filters "${suite}.*")
endforeach()
foreach(suite IN LISTS typed_suites)
  foreach(run IN LISTS BAGNOLD_BACKEND_RUNS)
    string(REPLACE ":" ";" run "${run}")
    list(GET run 0 label)
    list(GET run 1 backend)
    list(GET run 2 threads)
    add_test(NAME ${suite}.${label} COMMAND bagnold_tests --gtest_filter=${suite}/${backend}.*)
    set_tests_properties(${suite}.${label} PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=${threads}")
    list(APPEND filters "${suite}/${backend}.*")
  endforeach()
endforeach()
string(REPLACE ";" "\n" filters "${filters}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/ctest_filters.txt "${filters}\n")
add_test(NAME test_registration COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_registration.py
         $<TARGET_FILE:bagnold_tests> ${CMAKE_CURRENT_BINARY_DIR}/ctest_filters.txt)
set_tests_properties(test_registration PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=1")
# The source tree's layering (src/ folders include only lower ones; kernels/ free of MPI and I/O).
# Installed and used from outside: the prefix's binary and data, a find_package(bagnold) consumer.
if(NOT Kokkos_ENABLE_CUDA)
  add_test(NAME install COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR}
                                     ${Kokkos_DIR} ${CMAKE_CXX_COMPILER} ${CMAKE_COMMAND})
endif()
# docs/results.md is what scripts/results_table.py makes of the stored artifacts
add_test(NAME results_table COMMAND python3 ${CMAKE_SOURCE_DIR}/scripts/results_table.py --check)
# perf/results/chute_resolution.{md,csv} are what perf/chute_resolution makes of the committed rows
add_test(NAME chute_resolution_table COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_chute_resolution_table.sh
                                             ${CMAKE_SOURCE_DIR})
add_test(NAME layers COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_layers.sh ${CMAKE_SOURCE_DIR})
# The C++ sources as .clang-format has them.
add_test(NAME format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_format.sh ${CMAKE_SOURCE_DIR})

# One scene on 1, 2 and 4 ranks (MPI), against the same scene on one rank without MPI; 4 ranks
# on 2 cores need --oversubscribe. CI runs as root, which Open MPI refuses unless told.
add_executable(bagnold_mpi_tests mpi_main.cpp test_mpi.cpp)
target_link_libraries(bagnold_mpi_tests PRIVATE bagnold_core GTest::GTest)
target_compile_definitions(bagnold_mpi_tests PRIVATE BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
set(BAGNOLD_MPI_ENV "OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")
foreach(ranks 1 2 4)
  add_test(NAME mpi_${ranks}_ranks COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${ranks} --oversubscribe
           -x OMP_NUM_THREADS=1 -x OMP_PROC_BIND=false $<TARGET_FILE:bagnold_mpi_tests>)
  set_tests_properties(mpi_${ranks}_ranks PROPERTIES ENVIRONMENT "${BAGNOLD_MPI_ENV}")
endforeach()
add_test(NAME mpi_runs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_mpi_runs.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(mpi_runs PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};${BAGNOLD_MPI_ENV}")
add_test(NAME output_faults COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_output_faults.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(output_faults PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};${BAGNOLD_MPI_ENV}")
add_test(NAME cluster_script COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_cluster_script.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(cluster_script PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};${BAGNOLD_MPI_ENV}")

# bagnold sweep end to end: a tiny grid, resume without redoing finished cases, failures, signals.
add_test(NAME sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(sweep PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")

# bagnold run + analyze end to end: run.h5/run.xmf, restart bit identity, SIGTERM checkpoints, plots.
add_test(NAME run_outputs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_run_outputs.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(run_outputs PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")

# perf/accuracy_cost on its reduced grid: every knob and effect still runs and gives a finite error.
if(BAGNOLD_ENABLE_PERF)
add_dependencies(bagnold_tests accuracy_probe)
if(BAGNOLD_ALL_PRECISIONS)  # its grid has the precision modes
  add_test(NAME accuracy_cost_quick COMMAND python3 ${CMAKE_SOURCE_DIR}/perf/accuracy_cost --quick --out ${CMAKE_BINARY_DIR}/accuracy-cost-quick --build ${CMAKE_BINARY_DIR})
  set_tests_properties(accuracy_cost_quick PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")
  # perf/precision_cost in short: each mode runs the benchmark, its summary names the precision,
  # and the peak memory per grain falls from double to mixed to float (speed is not checked)
  add_test(NAME precision_cost_quick COMMAND python3 ${CMAKE_SOURCE_DIR}/perf/precision_cost --steps 20 --repeat 1
           --check-memory --work ${CMAKE_BINARY_DIR}/precision-cost-quick --out ${CMAKE_BINARY_DIR}/precision-cost-quick
           --build ${CMAKE_BINARY_DIR})
  set_tests_properties(precision_cost_quick PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")
endif()
endif()
