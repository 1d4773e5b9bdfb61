// Helper for test_crash.cpp: writes a result file atomically and slowly, so that the test can
// kill it with SIGKILL in the middle of the write.
//   output_slow_writer FILE VALUE FRAMES DELAY_MS MARKER
// writes /x = [VALUE] and FRAMES trajectory frames, sleeping DELAY_MS after each; MARKER is
// created after the second frame (the test waits for it before killing); then commits.
#include "millwear/output/h5file.hpp"
#include "millwear/output/mpi_io.hpp"

#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

int main(int argc, char** argv) {
    if (argc != 6) {
        std::fprintf(stderr, "usage: %s FILE VALUE FRAMES DELAY_MS MARKER\n", argv[0]);
        return 2;
    }
    mw::output::prefer_romio(); // as millwear itself
    MPI_Init(&argc, &argv);
    int rc = 0;
    try {
        const double value = std::stod(argv[2]);
        const int frames = std::stoi(argv[3]);
        const int delay = std::stoi(argv[4]);
        auto f = mw::output::H5File::create_atomic(MPI_COMM_WORLD, argv[1]);
        const std::vector<double> x{value};
        f.write("/x", x, {1}, "m");
        const std::int64_t n = 20000;
        std::vector<mw::GlobalId> ids(static_cast<std::size_t>(n));
        std::vector<double> rows(static_cast<std::size_t>(3 * n), value);
        for (std::int64_t i = 0; i < n; ++i) ids[static_cast<std::size_t>(i)] = i;
        auto s = f.series("/particles/trajectory/position", 3, n, "m");
        for (int t = 0; t < frames; ++t) {
            s.append(ids, rows, t);
            if (t == 1) std::ofstream(argv[5]) << "writing\n";
            std::this_thread::sleep_for(std::chrono::milliseconds(delay));
        }
        f.commit();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "output_slow_writer: %s\n", e.what());
        rc = 1;
    }
    MPI_Finalize();
    return rc;
}
