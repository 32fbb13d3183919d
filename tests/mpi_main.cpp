// GoogleTest entry point for the tests that run under mpirun (tests/test_mpi.cpp): MPI first,
// then Kokkos; only rank 0 prints GoogleTest's report, and every rank's failure sets the exit code.
#include <gtest/gtest.h>

#include <Kokkos_Core.hpp>

#include "base/Comm.hpp"

int main(int argc, char** argv) {
  bagnold::MpiSession mpi(&argc, &argv);
  ::testing::InitGoogleTest(&argc, argv);
  const bagnold::Comm comm = mpi.comm();
  if (!comm.is_root()) {
    auto& listeners = ::testing::UnitTest::GetInstance()->listeners();
    delete listeners.Release(listeners.default_result_printer());
  }
  int failed = 0;
  {
    Kokkos::ScopeGuard kokkos(argc, argv);
    failed = RUN_ALL_TESTS();
  }
  return comm.max(static_cast<long>(failed)) != 0 ? 1 : 0;
}
