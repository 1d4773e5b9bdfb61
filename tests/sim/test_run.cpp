// End to end: a generic scene from its TOML file through sim::run_case to the HDF5 result, on
// all ranks and on one; the two files hold the same particles in id order.
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <cmath>
#include <filesystem>
#include <string>

using namespace mw;
namespace fs = std::filesystem;

namespace {
const fs::path data = fs::path(MW_SOURCE_DIR) / "tests/sim/data";
}

TEST_CASE("a generic scene runs end to end and writes its results in id order", "[run][io]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const io::CaseSpec c = io::load_case(data / "drop.toml");
    const fs::path all = fs::current_path() / ("run_world_np" + std::to_string(size) + ".h5");
    sim::RunOptions opt;
    opt.output = all;
    opt.progress = false;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    REQUIRE(fs::exists(all));
    REQUIRE_FALSE(fs::exists(all.string() + ".tmp"));

    // the same case on one rank
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);
    if (rank == 0) {
        const fs::path one = fs::current_path() / ("run_self_np" + std::to_string(size) + ".h5");
        opt.output = one;
        sim::run_case(self, c, opt);
        auto a = output::H5File::open_read(self, all);
        auto b = output::H5File::open_read(self, one);
        const auto xa = a.read_double("/particles/final/position");
        const auto xb = b.read_double("/particles/final/position");
        REQUIRE(xa.size() == 12);
        REQUIRE(xb.size() == 12);
        for (std::size_t k = 0; k < xa.size(); ++k) CHECK(xa[k] == Approx(xb[k]).margin(1e-12));
        const auto ids = a.read_int64("/particles/final/id");
        for (std::size_t k = 0; k < ids.size(); ++k) CHECK(ids[k] == static_cast<std::int64_t>(k));
        CHECK(a.attr_int64("/summary", "n_particles") == 4);
        CHECK(a.attr_int64("/summary", "ranks") == size);
        CHECK(a.attr_double("/summary", "particle_steps_per_second") > 0);
        const auto steps = a.attr_int64("/summary", "n_steps");
        CHECK(a.dims("/particles/trajectory/position")[0] == static_cast<hsize_t>(steps / 100 + 1));
        CHECK(a.units("/particles/final/position") == "m");
        // the balls fell and came to rest on the plane or on each other: no ball below it
        for (std::size_t k = 0; k < 4; ++k) CHECK(xa[3 * k + 1] > 0.007);
        CHECK(std::abs(a.attr_double("/summary", "energy_balance_error")) < 0.02);
        MPI_Comm_free(&self);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

TEST_CASE("a short mill run writes the same energies and forces on 1 and N ranks",
          "[run][io][mpi][mill]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    // A short, non-chaotic window: 300 balls falling onto the shell and the lifters.
    const std::vector<io::Override> o{io::parse_override("charge.count=300"),
                                      io::parse_override("run.settle_revolutions=0.002"),
                                      io::parse_override("run.record_revolutions=0.004")};
    const io::CaseSpec c = io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
    sim::RunOptions opt;
    opt.progress = false;
    opt.output = fs::current_path() / ("mill_world_np" + std::to_string(size) + ".h5");
    sim::run_case(MPI_COMM_WORLD, c, opt);
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);
    if (rank == 0) {
        sim::RunOptions one = opt;
        one.output = fs::current_path() / ("mill_self_np" + std::to_string(size) + ".h5");
        sim::run_case(self, c, one);
        const auto a = output::H5File::open_read(self, opt.output);
        const auto b = output::H5File::open_read(self, one.output);
        for (const char* path :
             {"/facets/impact_energy", "/facets/abrasion_energy", "/cells/impact_energy",
              "/cells/abrasion_energy", "/lifters/force_normal", "/lifters/force_tangential",
              "/particles/final/position", "/particles/final/impact_energy"}) {
            INFO(path);
            const auto x = a.read_double(path), y = b.read_double(path);
            REQUIRE(x.size() == y.size());
            double scale = 0;
            for (double v : y)
                if (std::isfinite(v)) scale = std::max(scale, std::abs(v));
            double worst = 0;
            for (std::size_t k = 0; k < x.size(); ++k)
                if (std::isfinite(x[k]) || std::isfinite(y[k]))
                    worst = std::max(worst, std::abs(x[k] - y[k]));
            INFO("largest difference " << worst << " of " << scale);
            CHECK(scale > 0);
            CHECK(worst <= 1e-9 * scale);
        }
        // the spectra count every collision event that ended in the window
        const auto e = a.attr_int64("/spectra/ball_wall", "events");
        CHECK(e > 0);
        CHECK(e == b.attr_int64("/spectra/ball_wall", "events"));
        MPI_Comm_free(&self);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}
