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
  test_hard_cases.cpp)
target_link_libraries(bagnold_tests PRIVATE bagnold_core GTest::GTest)
target_compile_definitions(bagnold_tests PRIVATE
  BAGNOLD_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  BAGNOLD_EXECUTABLE="$<TARGET_FILE:bagnold>")
add_dependencies(bagnold_tests bagnold)

# Host-only tests once; every typed test on every backend, OpenMP with 1 and 2 threads.
set(BAGNOLD_TEST_ENV "OMP_PROC_BIND=false")
add_test(NAME input_errors_and_laws COMMAND bagnold_tests --gtest_filter=SceneErrors.*:ContactLaws.*:BuiltPiles.*:TiltSchedules.*:RegimeMonitors.*:Analysis.*:Fits.*:RunFiles.*)
set_tests_properties(input_errors_and_laws PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=1")
if(Kokkos_ENABLE_SERIAL)
  add_test(NAME serial COMMAND bagnold_tests --gtest_filter=*/Serial.*)
  set_tests_properties(serial PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=1")
endif()
if(Kokkos_ENABLE_OPENMP)
  foreach(threads 1 2)
    add_test(NAME openmp_${threads}_threads COMMAND bagnold_tests --gtest_filter=*/OpenMP.*)
    set_tests_properties(openmp_${threads}_threads PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV};OMP_NUM_THREADS=${threads}")
  endforeach()
endif()
if(Kokkos_ENABLE_CUDA)
  add_test(NAME cuda COMMAND bagnold_tests --gtest_filter=*/Cuda.*)
endif()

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

# bagnold sweep end to end: a tiny grid, resume without redoing finished cases, failures, signals.
add_test(NAME sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_sweep.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(sweep PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")

# bagnold run + analyze end to end: run.h5/run.xmf, restart bit identity, SIGTERM checkpoints, plots.
add_test(NAME run_outputs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/test_run_outputs.sh $<TARGET_FILE:bagnold> ${CMAKE_SOURCE_DIR})
set_tests_properties(run_outputs PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")

# perf/accuracy_cost on its reduced grid: every knob and effect still runs and gives a finite error.
if(BAGNOLD_ENABLE_PERF)
add_dependencies(bagnold_tests accuracy_probe)
add_test(NAME accuracy_cost_quick COMMAND python3 ${CMAKE_SOURCE_DIR}/perf/accuracy_cost --quick --out ${CMAKE_BINARY_DIR}/accuracy-cost-quick --build ${CMAKE_BINARY_DIR})
set_tests_properties(accuracy_cost_quick PROPERTIES ENVIRONMENT "${BAGNOLD_TEST_ENV}")
endif()
