#pragma once
/// \file
/// This process's rank and the rank count of MPI_COMM_WORLD, for the tests (every test target
/// has tests/support on its include path through mw_test_main).
#include <mpi.h>

#include <filesystem>
#include <fstream>
#include <string>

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

/// Writes `text` to `p` on rank 0; every rank returns once it is written (collective).
inline void write_on_rank0(const std::filesystem::path& p, const std::string& text) {
    if (world_rank() == 0) std::ofstream(p) << text;
    MPI_Barrier(MPI_COMM_WORLD);
}

} // namespace mw::test
