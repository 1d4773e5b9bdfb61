// The wear cycle of `millwear run` (issue 5): every step's heights, V and V' are recorded, the
// lifter only loses material, the cycle resumes at a wear-step boundary bit for bit.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/io/case.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/walls.hpp"
#include "millwear/wear/volumes.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "profile_solver.hpp"
#include "resume.hpp"
#include <cmath>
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
    mw::test::resume_to_end(c, a);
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

namespace {

/// One ball of radius r thrown against lifter 0's leading face (a vertical flank 22 mm high) at
/// axial position z in a resting mill without gravity: it touches that face only. Returns the
/// recorded window's summary (collective).
sim::WindowSummary hit_leading_face(int axial, Real z) {
    const Real R = 0.275, L = 0.04, a = 0.022, r = 0.008;
    liner::MillConfig mc;
    mc.radius = R;
    mc.length = L;
    mc.n_lifters = 4;
    mc.theta0_deg = 100;
    mc.shell_material = mc.end_wall_material = mc.lifter_material = 1;
    liner::GridOptions go;
    go.segments = 8;
    go.axial_segments = axial;
    const sim::Walls walls(sim::MillWalls{
        liner::MillLiner(mc, liner::make_grid(liner::rectangle_profile(a, a), L, go)), 0.0, 0});
    sim::EngineConfig cfg;
    cfg.law.model = ContactModel::linear;
    cfg.law.k_n = 4.0e5;
    cfg.law.k_t = 3.0e5;
    cfg.law.tangential_damping_ratio = 0.75;
    cfg.law.materials = {{"steel", 7800.0, 2.0e11, 0.3}, {"liner", 7800.0, 2.0e11, 0.3}};
    cfg.law.pairs = {{0.2, 0.5}, {0.2, 0.4}, {0.2, 0.4}, {0.2, 0.4}};
    const Real m = ball_mass(7800.0, r);
    cfg.dt = 0.1 * 2 * std::sqrt(m / 4.0e5);
    cfg.gravity = Vec3::Zero();
    cfg.z_min = 0;
    cfg.z_max = L;
    // 1 mm ahead of the face at mid height, moving at 1 m/s against the rotation (-e_theta).
    const Real rho = R - a / 2, th = mc.theta0_deg * pi / 180 + (r + 0.001) / rho;
    const Vec3 centre(-rho * std::sin(th), rho * std::cos(th), z);
    const Vec3 velocity(std::cos(th), std::sin(th), 0);
    sim::Engine eng(MPI_COMM_WORLD, cfg, walls, {{centre, velocity, Vec3::Zero(), r, 0}});
    eng.set_recording(true);
    eng.run(200); // the approach (25 steps), the contact (about 16) and 4 mm away from the face
    return sim::summarise_window(eng, 1.0);
}

} // namespace

TEST_CASE("a lifter hit only on its leading face loses height at its leading edge",
          "[wear][cycle][flank]") {
    io::ObjectiveSpec obj;
    obj.coplanarity = io::Coplanarity::off; // one hot cell: enforced coplanarity would hold it
    // 2.75 mm cells of a lab lifter: the thesis' smoothing weights would outweigh the volume term
    // (docs/wear.md §5, "lambda on the Valderrama lab lifter")
    obj.lambda = obj.delta = 0;
    for (const int axial : {1, 2}) {
        // axial = 2: the ball hits the face in the second axial cell (z = 0.03 in [0.02, 0.04])
        const sim::WindowSummary w = hit_leading_face(axial, 0.03);
        const int n = w.n, m = w.m;
        REQUIRE(m == axial);
        REQUIRE(w.flank_impact_by_cell.size() == static_cast<std::size_t>(2 * m));
        Real top = 0;
        for (Real e : w.cell_impact) top += e;
        const Real lead = w.flank_impact_by_cell[static_cast<std::size_t>(m - 1)];
        INFO("axial cells " << m << ": leading flank " << lead << " J, top cells " << top << " J");
        CHECK(lead > 0);
        CHECK(top == 0);
        CHECK(lead == Approx(w.flank_impact).epsilon(1e-12));
        for (int q = 0; q < 2 * m; ++q)
            if (q != m - 1) CHECK(w.flank_impact_by_cell[static_cast<std::size_t>(q)] == 0);
        // The flank's energy wears the end cell whose nodes carry the face's top edge.
        const auto e_imp = wear::with_flank_energies(w.cell_impact, w.flank_impact_by_cell, n, m);
        const auto e_abr =
            wear::with_flank_energies(w.cell_abrasion, w.flank_abrasion_by_cell, n, m);
        CHECK(e_imp[static_cast<std::size_t>(m - 1)] == Approx(lead));
        const MPI_Comm comm = MPI_COMM_WORLD;
        // 1 mm of the first cell: W from its weighted energy
        liner::GridOptions go;
        go.segments = 8;
        go.axial_segments = axial;
        liner::LifterGrid g = liner::make_grid(liner::rectangle_profile(0.022, 0.022), 0.04, go);
        const Real ds = g.s_nodes[1] - g.s_nodes[0], dz = g.z_nodes[1] - g.z_nodes[0];
        const std::size_t hot = static_cast<std::size_t>(m - 1);
        const Real W = 1e-3 * ds * dz / (e_imp[hot] + 0.1 * e_abr[hot]);
        sim::WearProblem prob;
        prob.comm = comm;
        prob.grid = &g;
        prob.volume = wear::wear_volumes(e_imp, e_abr, {1.0, 0.1}, W);
        prob.length = g.length();
        prob.y_min = 0;
        prob.objective = &obj;
        const sim::WearOutcome o = apps::solve_profile(prob);
        INFO(o.converged_reason << ", V " << o.sum_V << ", V' " << o.sum_V_removed);
        CHECK(o.converged);
        // The leading edge (nodes i = 0) of the hit axial cell comes down, by more than the
        // nodes behind it; the trailing edge does not move.
        auto drop = [&](int i, int j) { return g.h[g.index(i, j)] - o.heights[g.index(i, j)]; };
        const Real edge = 0.5 * (drop(0, m - 1) + drop(0, m));
        CHECK(edge > 2e-4);
        CHECK(edge > 0.5 * (drop(2, m - 1) + drop(2, m)));
        for (int j = 0; j <= m; ++j) CHECK(drop(n, j) == 0);
        if (m == 2) CHECK(drop(0, 0) == 0); // not hit there
    }
}

TEST_CASE("every wear step records its convergence and S^2 terms; a capped solve is flagged",
          "[wear][cycle][convergence]") {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    for (const bool capped : {false, true}) {
        std::vector<io::Override> o{
            io::parse_override("charge.count=400"),
            io::parse_override("run.settle_revolutions=0.03"),
            io::parse_override("run.record_revolutions=0.03"),
            io::parse_override("wear.steps=1"),
            io::parse_override("wear.target_area_fraction=0.05"),
            io::parse_override("wear.require_convergence=false"),
        };
        // no iteration allowed: every multiplier round of the volume constraint stops at its cap
        // (with one, the warm-started rounds converge between them)
        if (capped) o.push_back(io::parse_override("wear.objective.tao.tao_max_it=0"));
        const io::CaseSpec c =
            io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
        REQUIRE(!c.wear->require_convergence);
        sim::RunOptions opt;
        opt.progress = false;
        opt.solver = apps::solve_profile;
        opt.output = name(capped ? "wear_capped" : "wear_record", size);
        sim::run_case(MPI_COMM_WORLD, c, opt);
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
        const std::string g = "/wear/step_000";
        const std::string reason = f.attr_string(g, "converged_reason");
        INFO((capped ? "capped: " : "") << reason);
        CHECK(f.attr_int64(g, "converged") == (capped ? 0 : 1));
        CHECK(reason.find(capped ? "DIVERGED_MAXITS" : "CONVERGED") != std::string::npos);
        if (capped) CHECK(f.attr_int64(g, "iterations") == 0);
        CHECK(f.attr_int64(g, "multiplier_rounds") >= 0);
        double sum = 0;
        for (const char* t : sim::kS2Terms) sum += f.attr_double(g, std::string("S2_") + t);
        CHECK(sum == Approx(f.attr_double(g, "objective_S2")).epsilon(1e-12));
        CHECK(f.attr_double(g, "S2_volume") > 0);
        CHECK(f.read_double(g + "/flank_impact_energy").size() == 2);
    }
}
