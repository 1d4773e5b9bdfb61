// The wear cycle of `millwear run` (issue 5): every step's heights, V and V' are recorded, the
// lifter only loses material, the cycle resumes at a wear-step boundary bit for bit.
#include "millwear/io/case.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "profile_solver.hpp"
#include <filesystem>

using namespace mw;
namespace fs = std::filesystem;

namespace {

io::CaseSpec tiny_wear_case() {
    const std::vector<io::Override> o{
        io::parse_override("charge.count=400"),
        io::parse_override("run.settle_revolutions=0.03"),
        io::parse_override("run.record_revolutions=0.03"),
        io::parse_override("wear.steps=3"),
        io::parse_override("wear.target_area_fraction=0.2"),
        io::parse_override("wear.a_impact=1.0"),
        io::parse_override("wear.a_abrasion=0.1"),
    };
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

std::string name(const char* what, int size) {
    return (fs::current_path() / (std::string(what) + "_np" + std::to_string(size) + ".h5"))
        .string();
}

} // namespace

TEST_CASE("the wear cycle records every step and the lifter only loses material; it resumes at "
          "a wear-step boundary bit for bit",
          "[wear][cycle][checkpoint]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    optimise::PetscSession petsc(MPI_COMM_WORLD);
    const io::CaseSpec c = tiny_wear_case();
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = apps::solve_profile;
    opt.output = name("wear_whole", size);
    sim::run_case(MPI_COMM_WORLD, c, opt);

    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    REQUIRE(f.attr_int64("/wear", "steps") == 3);
    std::vector<double> prev = f.read_double("/wear/step_000/height");
    double removed_total = 0;
    for (int k = 1; k <= 3; ++k) {
        const std::string g = "/wear/step_00" + std::to_string(k);
        const auto h = f.read_double(g + "/height");
        REQUIRE(h.size() == prev.size());
        for (std::size_t q = 0; q < h.size(); ++q) CHECK(h[q] <= prev[q] + 1e-12);
        const std::string p = "/wear/step_00" + std::to_string(k - 1);
        const auto V = f.read_double(p + "/predicted_volume");
        const auto Vr = f.read_double(p + "/removed_volume");
        double sv = 0, svr = 0;
        for (double x : V) sv += x;
        for (double x : Vr) svr += x;
        removed_total += svr;
        CHECK(sv > 0);
        CHECK(svr > 0);
        CHECK(f.has_attr(p, "power_W"));
        prev = h;
    }
    CHECK(removed_total > 0);

    // stopped inside the second window, resumed: the same final heights, bit for bit
    sim::RunOptions a = opt;
    a.output = name("wear_parts", size);
    const std::int64_t per = f.attr_int64("/summary", "n_steps") / 3;
    a.stop_after = per + per / 2;
    sim::run_case(MPI_COMM_WORLD, c, a);
    a.stop_after = 0;
    a.resume = sim::checkpoint_path(a.output);
    sim::run_case(MPI_COMM_WORLD, c, a);
    const auto g = output::H5File::open_read(MPI_COMM_WORLD, a.output);
    const auto x = f.read_double("/wear/step_003/height"),
               y = g.read_double("/wear/step_003/height");
    REQUIRE(x.size() == y.size());
    for (std::size_t q = 0; q < x.size(); ++q) CHECK(x[q] == y[q]);
}
