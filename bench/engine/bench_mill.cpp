// Step throughput of a mill case, driven through sim::build_scene and sim::Engine directly (as
// bench_step.cpp does for a box), so that engine settings can be swept in metres (--skin; the
// case key is scene.skin, a multiple of the smallest radius) and the records one by one. Usage
// (under mpirun for several ranks):
//
//   bench_mill CASE.toml [--settle N] [--steps M] [--skin S] [--record 0|1] [--book LIST]
//              [--set KEY=VALUE]...
//
// --book LIST: the engine records kept (sim::Bookkeeping; no case key exists for the first
// three): a comma list of facets, balls, lifters, spectra, or "none"; default: the case's
// (all on unless output.spectra.enabled = false).
// Runs N steps with recording off, then M timed steps with recording on (default; --record 0
// keeps it off), and prints one CSV line on rank 0:
//   ranks,balls,settle,steps,seconds,particle_steps_per_s,rebuilds,skin_m,halo_bytes_sum,
//   halo_bytes_max,engine_bytes_sum,peak_rss_kb_sum,pairs_sum,power_W
// halo_bytes_* are Engine::halo_bytes_per_step() after the timed steps (summed / largest over
// ranks); engine_bytes is Engine::memory_bytes(); peak_rss is getrusage(RUSAGE_SELF).ru_maxrss
// summed over ranks [kB]; power_W = omega x mean drive torque over the timed steps.
#include "millwear/core/error.hpp"
#include "millwear/core/free_heap.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/mpi_io.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/scene.hpp"

#include <mpi.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <sys/resource.h>
#include <vector>

using namespace mw;

namespace {

[[noreturn]] void usage(const char* why) {
    std::fprintf(stderr,
                 "bench_mill: %s\nusage: bench_mill CASE.toml [--settle N] [--steps M] [--skin S] "
                 "[--record 0|1] [--set KEY=VALUE]...\n",
                 why);
    MPI_Abort(MPI_COMM_WORLD, 2);
    std::exit(2);
}

long long to_count(const char* s, const char* what) {
    char* end = nullptr;
    const long long v = std::strtoll(s, &end, 10);
    if (end == s || *end != '\0' || v < 0) usage(what);
    return v;
}

} // namespace

int main(int argc, char** argv) {
    mw::configure_heap();       // before any large block (docs/performance.md §5)
    mw::output::prefer_romio(); // as millwear itself
    MPI_Init(&argc, &argv);
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    if (argc < 2) usage("no case file");
    const std::string case_file = argv[1];
    long long settle = 2000, steps = 5000;
    double skin = 0;
    bool record = true;
    std::string book = "case";
    std::vector<io::Override> sets;
    for (int k = 2; k < argc; ++k) {
        const std::string a = argv[k];
        if (k + 1 >= argc) usage("option without a value");
        const char* v = argv[++k];
        if (a == "--settle")
            settle = to_count(v, "--settle takes a count >= 0");
        else if (a == "--steps")
            steps = to_count(v, "--steps takes a count >= 0");
        else if (a == "--record")
            record = to_count(v, "--record takes 0 or 1") != 0;
        else if (a == "--book")
            book = v;
        else if (a == "--skin") {
            char* end = nullptr;
            skin = std::strtod(v, &end);
            if (end == v || *end != '\0' || !(skin >= 0)) usage("--skin takes a length >= 0 [m]");
        } else if (a == "--set")
            sets.push_back(io::parse_override(v));
        else
            usage("unknown option");
    }
    int rc = 0;
    try {
        const io::CaseSpec c = io::load_case(case_file, sets);
        sim::Scene scene = sim::build_scene(c, sim::scene_part(MPI_COMM_WORLD));
        if (skin > 0) scene.engine.skin = skin; // else the case's scene.skin
        if (book != "case") {
            sim::Bookkeeping& b = scene.engine.book;
            b.facet_energies = b.ball_energies = b.lifter_forces = b.spectra = false;
            std::string rest = book == "none" ? std::string() : book;
            while (!rest.empty()) {
                const auto comma = rest.find(',');
                const std::string w = rest.substr(0, comma);
                rest = comma == std::string::npos ? std::string() : rest.substr(comma + 1);
                if (w == "facets")
                    b.facet_energies = true;
                else if (w == "balls")
                    b.ball_energies = true;
                else if (w == "lifters")
                    b.lifter_forces = true;
                else if (w == "spectra")
                    b.spectra = true;
                else
                    usage("--book takes none or a comma list of facets, balls, lifters, spectra");
            }
        }
        // the engine frees the particle list once the balls are in its store
        sim::Engine eng = sim::make_engine(MPI_COMM_WORLD, scene);
        eng.run(settle);
        eng.set_recording(record);
        const Real torque_time0 = eng.ledger().rec_torque_time, time0 = eng.ledger().rec_time;
        const auto rb0 = eng.rebuilds();
        MPI_Barrier(MPI_COMM_WORLD);
        const auto t0 = std::chrono::steady_clock::now();
        eng.run(steps);
        MPI_Barrier(MPI_COMM_WORLD);
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        // Torque integral: each rank holds its own balls' share.
        double tt = eng.ledger().rec_torque_time - torque_time0, tt_sum = 0;
        MPI_Reduce(&tt, &tt_sum, 1, MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
        const double rec_time = eng.ledger().rec_time - time0;
        unsigned long loc[3] = {eng.halo_bytes_per_step(), eng.memory_bytes(), eng.n_pairs()};
        unsigned long sum[3] = {0, 0, 0}, halo_max = 0;
        MPI_Reduce(loc, sum, 3, MPI_UNSIGNED_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
        MPI_Reduce(&loc[0], &halo_max, 1, MPI_UNSIGNED_LONG, MPI_MAX, 0, MPI_COMM_WORLD);
        rusage ru{};
        getrusage(RUSAGE_SELF, &ru);
        long rss = ru.ru_maxrss, rss_sum = 0;
        MPI_Reduce(&rss, &rss_sum, 1, MPI_LONG, MPI_SUM, 0, MPI_COMM_WORLD);
        const auto n = eng.global_count();
        if (rank == 0)
            std::printf("%d,%lld,%lld,%lld,%.4f,%.5g,%lld,%.4g,%lu,%lu,%lu,%ld,%lu,%.6g\n", size,
                        static_cast<long long>(n), settle, steps, el,
                        static_cast<double>(n) * static_cast<double>(steps) / el,
                        static_cast<long long>(eng.rebuilds() - rb0), eng.config().skin, sum[0],
                        halo_max, sum[1], rss_sum, sum[2],
                        rec_time > 0 ? eng.walls().omega() * tt_sum / rec_time : 0.0);
    } catch (const InputError& e) {
        std::fprintf(stderr, "bench_mill: %s\n", e.what());
        rc = 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_mill: %s\n", e.what());
        rc = 1;
    }
    MPI_Finalize();
    return rc;
}
