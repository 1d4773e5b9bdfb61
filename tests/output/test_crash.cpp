// Crash safety: a writer killed with SIGKILL in the middle of writing leaves the previous complete
// result readable with its old content. The writer is a separate program (a forked child that
// exec()s output_slow_writer as an MPI singleton), so the kill hits a real process mid-write.
#include "millwear/output/h5file.hpp"

#include <catch2/catch.hpp>
#include <hdf5.h>
#include <mpi.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

extern char** environ;

namespace fs = std::filesystem;

namespace {

/// Starts the slow writer with the environment of this process minus the MPI launcher's
/// variables (so that it initialises as an independent singleton).
pid_t start_writer(const fs::path& file, double value, int frames, int delay_ms,
                   const fs::path& marker) {
    std::vector<std::string> env;
    for (char** e = environ; *e != nullptr; ++e) {
        const std::string v = *e;
        if (v.rfind("OMPI_", 0) == 0 || v.rfind("PMIX_", 0) == 0 || v.rfind("OPAL_", 0) == 0 ||
            v.rfind("PRTE_", 0) == 0)
            continue;
        env.push_back(v);
    }
    env.emplace_back("OMPI_ALLOW_RUN_AS_ROOT=1");
    env.emplace_back("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1");
    std::vector<std::string> args{MW_SLOW_WRITER,           file.string(),
                                  std::to_string(value),    std::to_string(frames),
                                  std::to_string(delay_ms), marker.string()};
    std::vector<char*> argv, envp;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    const pid_t pid = fork();
    if (pid == 0) {
        execve(MW_SLOW_WRITER, argv.data(), envp.data());
        _exit(127);
    }
    return pid;
}

/// /x read with the serial HDF5 API, or NaN-free sentinel -1 if the file does not open.
double read_x(const fs::path& file) {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    if (f < 0) return -1;
    double x = -1;
    const hid_t d = H5Dopen2(f, "/x", H5P_DEFAULT);
    if (d >= 0) {
        H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, &x);
        H5Dclose(d);
    }
    H5Fclose(f);
    return x;
}

} // namespace

TEST_CASE("SIGKILL during a write leaves the previous result intact", "[output][crash]") {
    const fs::path file = "crash.h5";
    const fs::path tmp = "crash.h5.tmp";
    const fs::path marker = "crash.marker";
    fs::remove(file);
    fs::remove(marker);
    { // the previous complete result, value 1
        auto f = mw::output::H5File::create_atomic(MPI_COMM_SELF, file);
        const std::vector<double> x{1.0};
        f.write("/x", x, {1}, "m");
        f.commit();
    }
    REQUIRE(read_x(file) == 1.0);

    // A writer of value 2 with 100 frames at 50 ms each (5 s): killed after its second frame.
    const pid_t pid = start_writer(file, 2.0, 100, 50, marker);
    REQUIRE(pid > 0);
    const auto t0 = std::chrono::steady_clock::now();
    while (!fs::exists(marker) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(20))
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    REQUIRE(fs::exists(marker));
    CHECK(fs::exists(tmp)); // it is in the middle of writing
    REQUIRE(kill(pid, SIGKILL) == 0);
    int status = 0;
    REQUIRE(waitpid(pid, &status, 0) == pid);
    CHECK(WIFSIGNALED(status));
    CHECK(WTERMSIG(status) == SIGKILL);

    // The old result opens and holds the old content; the killed run's tmp is left behind.
    CHECK(read_x(file) == 1.0);
    {
        auto r = mw::output::H5File::open_read(MPI_COMM_SELF, file);
        CHECK(r.read_double("/x") == std::vector<double>{1.0});
        CHECK_FALSE(r.exists("/particles/trajectory/position"));
    }
    CHECK(fs::exists(tmp));

    // The same writer left alone replaces the result (and clears the stale tmp).
    fs::remove(marker);
    const pid_t pid2 = start_writer(file, 2.0, 3, 0, marker);
    REQUIRE(pid2 > 0);
    REQUIRE(waitpid(pid2, &status, 0) == pid2);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    CHECK(read_x(file) == 2.0);
    CHECK_FALSE(fs::exists(tmp));
}
