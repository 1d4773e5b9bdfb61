#pragma once
/// \file
/// This process's rank and the rank count of MPI_COMM_WORLD, for the tests (every test target
/// has tests/support on its include path through mw_test_main).
#include <mpi.h>

namespace mw::test {

inline int world_rank() {
    int r = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}
inline int world_size() {
    int s = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &s);
    return s;
}

} // namespace mw::test
