// The wear cycle of `millwear run` (issue 5): every step's heights, V and V' are recorded, the
// lifter only loses material, the cycle resumes at a wear-step boundary bit for bit.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/io/case.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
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

namespace {
/// The Lethabo lifter as the wear cycle holds it, 3 cells of 2 cm along z.
liner::LifterGrid lethabo_grid(liner::Discretisation disc, int axial) {
    liner::GridOptions opt;
    opt.resample = liner::Resample::keep;
    opt.axial_segments = axial;
    opt.discretisation = disc;
    opt.pivot_s = 0.211; // under the valley, 20 cm below the shell
    opt.pivot_h = -0.2;
    return liner::make_grid(
        liner::read_profile_csv((fs::path(MW_SOURCE_DIR) / "mesh/lethabo/unworn.csv").string()),
        0.02 * axial, opt);
}
/// 12 mm of wear per cell (18 mm at the leading edge), more than the 10 mm end nodes have.
std::vector<Real> deep_wear(const liner::LifterGrid& g) {
    std::vector<Real> V;
    for (int i = 0; i < g.n(); ++i)
        for (int j = 0; j < g.m(); ++j) {
            const Real ds = g.s_nodes[i + 1] - g.s_nodes[i], dz = g.z_nodes[j + 1] - g.z_nodes[j];
            V.push_back(0.012 * (1.5 - Real(i) / g.n()) * ds * dz);
        }
    return V;
}
} // namespace

TEST_CASE("the cycle's profile update keeps end nodes on the shell and lets interior nodes go "
          "below 0, in 2D, 3D vertical and 3D radial",
          "[wear][cycle]") {
    io::ObjectiveSpec obj;
    for (auto [disc, axial] : {std::pair{liner::Discretisation::vertical, 1},
                               std::pair{liner::Discretisation::vertical, 3},
                               std::pair{liner::Discretisation::radial, 3}}) {
        liner::LifterGrid g = lethabo_grid(disc, axial);
        sim::WearProblem prob;
        prob.comm = MPI_COMM_WORLD;
        prob.grid = &g;
        prob.volume = deep_wear(g);
        prob.length = g.length();
        prob.y_min = -0.03;
        prob.objective = &obj;
        const sim::WearOutcome o = apps::solve_profile(prob);
        INFO("axial cells " << axial << ", radial " << (disc == liner::Discretisation::radial)
                            << ": " << o.converged_reason << ", V " << o.sum_V << ", V' "
                            << o.sum_V_removed);
        REQUIRE(o.heights.size() == g.h.size());
        CHECK(o.converged_reason.find("CONVERGED") != std::string::npos);
        CHECK(std::abs(o.sum_V_removed - o.sum_V) <= 0.05 * o.sum_V);
        CHECK(o.max_coplanarity_residual <= 1e-9);
        for (int j = 0; j <= g.m(); ++j) {
            CHECK(o.heights[g.index(0, j)] >= -1e-12);
            CHECK(o.heights[g.index(g.n(), j)] >= -1e-12);
            CHECK(o.heights[g.index(21, j)] < -0.005); // the valley below the reference line
        }
        for (Real h : o.heights) CHECK(h >= -0.03 - 1e-12);
        CHECK(o.nodes_at_y_min.empty());
        const std::vector<Real> s_before = g.s;
        g.set_heights(o.heights);
        if (disc == liner::Discretisation::radial)
            CHECK(std::abs(g.s[g.index(3, 0)] - s_before[g.index(3, 0)]) > 1e-5);
        else
            CHECK(g.s == s_before);
    }
}
