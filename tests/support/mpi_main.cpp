// Shared main for every test executable: MPI is initialised once per process. Non-root ranks
// write their report to a per-rank file so ctest output stays readable, and the exit code is the
// worst over all ranks so a failure on rank 1 fails the test.
#define CATCH_CONFIG_RUNNER
#include "millwear/output/mpi_io.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <string>

int main(int argc, char** argv) {
    mw::output::prefer_romio(); // as millwear itself
    MPI_Init(&argc, &argv);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);

    Catch::Session session;
    int rc = session.applyCommandLine(argc, argv);
    if (rc == 0) {
        if (rank != 0)
            session.configData().outputFilename = "catch-rank" + std::to_string(rank) + ".log";
        rc = session.run();
    }
    int worst = 0;
    MPI_Allreduce(&rc, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    MPI_Finalize();
    return worst;
}
