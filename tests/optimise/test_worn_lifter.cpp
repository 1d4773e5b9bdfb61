// A worn 3D lifter is always a valid lifter (issue 27): the wear grid of the full-length Lethabo
// mill (cases/lethabo/full3d.toml: 43 x 21 nodes over 5.79 m, the case's objective, y_min and
// floors), driven by an energy map recorded by that case and by adversarial variants of it (a
// single hot cell, a hot end row, holes). After every update the worn lifter mesh passes
// MillLiner's checks (CGAL: no self-intersection, no inverted or degenerate facet) and the
// removed volume matches the predicted one within 1 %.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (petsc_listener.hpp)
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/wear/volumes.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "petsc_listener.hpp"
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

using namespace mw;

namespace {

const std::string kSource = MW_SOURCE_DIR;

/// Cell energies of one lifter, mean over the lifters [J]: top cells [n m] (i m + j), flanks
/// [2 m] (leading j, then trailing).
struct EnergyMap {
    std::vector<Real> impact, abrasion, flank_impact, flank_abrasion;
};

/// tests/optimise/data/lethabo_full3d_cells.csv: rows i,j,impact_J,abrasion_J; i = -1 is the
/// leading flank of axial cell j, i = n the trailing flank.
EnergyMap read_map(const std::string& path, int n, int m) {
    std::ifstream f(path);
    REQUIRE(f.good());
    EnergyMap e;
    e.impact.assign(static_cast<std::size_t>(n * m), -1);
    e.abrasion = e.impact;
    e.flank_impact.assign(static_cast<std::size_t>(2 * m), -1);
    e.flank_abrasion = e.flank_impact;
    std::string line;
    int rows = 0;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#' || line[0] == 'i') continue;
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream ss(line);
        int i = 0, j = 0;
        Real a = 0, b = 0;
        REQUIRE(static_cast<bool>(ss >> i >> j >> a >> b));
        REQUIRE(j >= 0);
        REQUIRE(j < m);
        REQUIRE(i >= -1);
        REQUIRE(i <= n);
        const auto q = static_cast<std::size_t>(i < 0 ? j : (i == n ? m + j : i * m + j));
        auto& ei = i < 0 || i == n ? e.flank_impact : e.impact;
        auto& ea = i < 0 || i == n ? e.flank_abrasion : e.abrasion;
        ei[q] = a;
        ea[q] = b;
        ++rows;
    }
    REQUIRE(rows == (n + 2) * m);
    return e;
}

liner::MillLiner lethabo_full3d() {
    liner::MillConfig cfg;
    cfg.radius = 4.267 / 2;
    cfg.length = 5.79;
    cfg.n_lifters = 30;
    liner::GridOptions opt;
    opt.resample = liner::Resample::keep;
    opt.axial_segments = 20;
    return liner::MillLiner(
        cfg, liner::make_grid(liner::read_profile_csv(kSource + "/mesh/lethabo/unworn.csv"),
                              cfg.length, opt));
}

/// The update's grid: the lifter's nodes, with the shell below its end nodes.
optimise::Grid3D update_grid(const liner::LifterGrid& g) {
    optimise::Grid3D grid;
    grid.s_nodes = g.s_nodes;
    grid.z_nodes = g.z_nodes;
    grid.y = g.h;
    grid.y_floor = liner::shell_floor(g);
    return grid;
}

/// The map's V on the grid (flank energies on the end cells), W calibrated as the case does
/// (38.5 % of the lifter volume in 8 steps).
std::vector<Real> predicted_volumes(const liner::LifterGrid& g, const EnergyMap& map) {
    const int n = g.n(), m = g.m();
    const auto ei = wear::with_flank_energies(map.impact, map.flank_impact, n, m);
    const auto ea = wear::with_flank_energies(map.abrasion, map.flank_abrasion, n, m);
    const wear::EnergyWeights ew{1.0, 0.1};
    const Real W = wear::calibrate_rate_for_volume(wear::grid_volume(g.s_nodes, g.z_nodes, g.h), ei,
                                                   ea, ew, 0.385, 8);
    return wear::wear_volumes(ei, ea, ew, W);
}

/// `steps` profile updates of the Lethabo grid with the map's V each time, W calibrated as the
/// case does (38.5 % of the lifter volume in 8 steps): every worn mesh valid, sum V' = sum V
/// within 1 %.
void wear_life(MPI_Comm comm, const EnergyMap& map, int steps, const char* what,
               optimise::FixedNodes rule = optimise::FixedNodes::isolated) {
    liner::MillLiner mill = lethabo_full3d();
    const liner::LifterGrid& g = mill.grid();
    const std::vector<Real> V = predicted_volumes(g, map);
    optimise::Weights w; // cases/lethabo/full3d.toml: lambda 10, delta 10, kappa 0.1, enforce
    w.fixed_nodes = rule;
    int at_shell = 0;
    Real ratio_lo = 1e300, ratio_hi = -1e300;
    for (int step = 1; step <= steps; ++step) {
        const optimise::Grid3D grid = update_grid(g);
        const optimise::SolveReport r = optimise::solve_3d(comm, grid, V, w, -0.03);
        at_shell = static_cast<int>(r.nodes_at_floor.size());
        INFO(what << ", step " << step << ": " << r.converged_reason << ", V " << r.sum_V
                  << " m^3, V' " << r.sum_V_removed << " m^3, " << r.fixed_nodes << " fixed nodes, "
                  << at_shell << " end nodes on the shell");
        CHECK(r.converged);
        CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
        CHECK(r.max_coplanarity_residual <= 1e-9);
        REQUIRE_NOTHROW(mill.set_heights(r.y_new)); // RunFailure naming the problem otherwise
        ratio_lo = std::min(ratio_lo, r.sum_V_removed / r.sum_V);
        ratio_hi = std::max(ratio_hi, r.sum_V_removed / r.sum_V);
    }
    WARN(what << ": " << steps << " updates, the worn mesh valid after each; " << at_shell
              << " end nodes on the shell at the end; sum V'/sum V " << ratio_lo << " .. "
              << ratio_hi);
}

EnergyMap recorded() {
    return read_map(kSource + "/tests/optimise/data/lethabo_full3d_cells.csv", 42, 20);
}

} // namespace

TEST_CASE("Lethabo full3d: the recorded energy map wears a valid lifter for the whole life",
          "[optimise][worn][mpi]") {
    wear_life(MPI_COMM_WORLD, recorded(), 8, "recorded map");
}

TEST_CASE("Lethabo full3d: adversarial maps wear a valid lifter", "[optimise][worn][mpi]") {
    const int n = 42, m = 20;
    const EnergyMap base = recorded();
    {
        EnergyMap e = base; // one cell in the middle of the lifter and the mill takes 100 x
        e.impact[static_cast<std::size_t>(10 * m + 10)] *= 100;
        e.abrasion[static_cast<std::size_t>(10 * m + 10)] *= 100;
        wear_life(MPI_COMM_WORLD, e, 2, "single hot cell");
    }
    {
        EnergyMap e = base; // the cells at the feed end wall and the leading edge take 10 x
        for (int i = 0; i < n; ++i) {
            e.impact[static_cast<std::size_t>(i * m)] *= 10;
            e.abrasion[static_cast<std::size_t>(i * m)] *= 10;
        }
        for (int j = 0; j < m; ++j) {
            e.impact[static_cast<std::size_t>(j)] *= 10;
            e.flank_impact[static_cast<std::size_t>(j)] *= 10;
        }
        wear_life(MPI_COMM_WORLD, e, 2, "hot end rows");
    }
    {
        EnergyMap e = base; // a fifth of the cells without energy, and a 2 x 2 hole
        std::mt19937 rng(5);
        std::uniform_real_distribution<Real> u(0, 1);
        for (std::size_t q = 0; q < e.impact.size(); ++q)
            if (u(rng) < 0.2) e.impact[q] = e.abrasion[q] = 0;
        for (int i : {30, 31})
            for (int j : {5, 6}) e.impact[static_cast<std::size_t>(i * m + j)] = 0;
        for (int i : {30, 31})
            for (int j : {5, 6}) e.abrasion[static_cast<std::size_t>(i * m + j)] = 0;
        wear_life(MPI_COMM_WORLD, e, 2, "holes");
        // The thesis' rule holds every corner of the fifth of the cells without energy: with
        // enforced coplanarity (y' - y = a_i + b_j) those nodes hold the whole lifter.
        liner::MillLiner mill = lethabo_full3d();
        const liner::LifterGrid& g = mill.grid();
        const optimise::Grid3D grid = update_grid(g);
        const auto V = predicted_volumes(g, e);
        optimise::Weights w;
        w.fixed_nodes = optimise::FixedNodes::thesis;
        const auto th = optimise::solve_3d(MPI_COMM_WORLD, grid, V, w, -0.03);
        w.fixed_nodes = optimise::FixedNodes::isolated;
        const auto iso = optimise::solve_3d(MPI_COMM_WORLD, grid, V, w, -0.03);
        WARN("holes, fixed nodes: thesis "
             << th.fixed_nodes << " of " << g.h.size()
             << " fixed, sum V'/sum V = " << th.sum_V_removed / th.sum_V << "; isolated "
             << iso.fixed_nodes << " fixed, " << iso.sum_V_removed / iso.sum_V);
        CHECK(th.sum_V_removed < 0.01 * th.sum_V);
        CHECK(std::abs(iso.sum_V_removed - iso.sum_V) <= 0.01 * iso.sum_V);
    }
}

// The 3D update with the Vec split along z across the ranks (tao_solve_3d: each rank owns a block
// of axial node columns) gives the profile of the serial solve on the recorded map, step after
// step. Registered on 2 ranks (test_optimise_worn_lifter.ranks.np2); hidden from the 1-rank run,
// where MPI_COMM_WORLD is MPI_COMM_SELF.
TEST_CASE("Lethabo full3d: the distributed update equals the serial one on the recorded map",
          "[.][ranks][optimise][worn][mpi]") {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    liner::MillLiner mill = lethabo_full3d();
    const liner::LifterGrid& g = mill.grid();
    const std::vector<Real> V = predicted_volumes(g, recorded());
    const optimise::Weights w; // the case's objective: lambda 10, delta 10, kappa 0.1, enforce
    for (int step = 1; step <= 2; ++step) {
        const optimise::Grid3D grid = update_grid(g);
        const auto dist = optimise::solve_3d(MPI_COMM_WORLD, grid, V, w, -0.03);
        const auto serial = optimise::solve_3d(MPI_COMM_SELF, grid, V, w, -0.03);
        REQUIRE(dist.y_new.size() == serial.y_new.size());
        Real diff = 0, depth = 0;
        for (std::size_t q = 0; q < dist.y_new.size(); ++q) {
            diff = std::max(diff, std::abs(dist.y_new[q] - serial.y_new[q]));
            depth = std::max(depth, grid.y[q] - serial.y_new[q]);
        }
        WARN("recorded map, step " << step << ", " << size << " ranks: " << dist.converged_reason
                                   << " in " << dist.iterations << " iterations (serial "
                                   << serial.iterations << "), deepest drop " << depth
                                   << " m, max |y'(distributed) - y'(serial)| = " << diff << " m");
        CHECK(dist.converged);
        CHECK(serial.converged);
        CHECK(depth > 1e-4); // the step wore the lifter: the comparison is not of two copies of y
        CHECK(diff <= 1e-9);
        REQUIRE_NOTHROW(mill.set_heights(dist.y_new));
    }
}

// The default axial smoothing of the 3D update (docs/wear.md "3D: coplanarity and the axial
// smoothing"): with enforced coplanarity a cell's V' sees b_j + b_{j+1} of the update
// y' - y = a_i + b_j only, so the alternation of neighbouring node columns is held by the axial
// smoothing (delta + kappa ds^2 dz^4) alone. Criterion for the default: on the recorded map the
// odd-even mode (largest second difference of the interior column means of the depth, over the mean
// depth) stays under 5 % of the mean depth, with sum V' within 0.1 % of sum V (delta = 10 alone,
// kappa = 0, gives 0.50).
TEST_CASE("Lethabo full3d: the default axial smoothing leaves no odd-even ridge along the mill",
          "[optimise][worn]") {
    liner::MillLiner mill = lethabo_full3d();
    const liner::LifterGrid& g = mill.grid();
    const int n = g.n(), m = g.m();
    const std::vector<Real> V = predicted_volumes(g, recorded());
    const optimise::Grid3D grid = update_grid(g);
    const optimise::Weights w; // the defaults: enforce, the default delta
    const auto r = optimise::solve_3d(MPI_COMM_SELF, grid, V, w, -0.03);
    REQUIRE(r.converged);
    std::vector<Real> col(static_cast<std::size_t>(m + 1), 0.0);
    Real mean = 0;
    for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= m; ++j) {
            const Real d = g.h[g.index(i, j)] - r.y_new[g.index(i, j)];
            col[static_cast<std::size_t>(j)] += d / (n + 1);
            mean += d / ((n + 1) * (m + 1));
        }
    Real zigzag = 0; // interior columns 2 .. m-2: not the end drop
    for (int j = 3; j <= m - 3; ++j) {
        const auto q = static_cast<std::size_t>(j);
        zigzag = std::max(zigzag, std::abs(col[q - 1] - 2 * col[q] + col[q + 1]));
    }
    const Real ds = (g.s_nodes.back() - g.s_nodes.front()) / n / w.length_unit;
    const Real dz = g.length() / m / w.length_unit;
    WARN("recorded map, delta " << w.delta << " + kappa " << w.axial_smoothing << " x "
                                << ds * ds * dz * dz * dz * dz << ": odd-even " << zigzag / mean
                                << " of the mean depth " << mean
                                << " m, sum V'/sum V = " << r.sum_V_removed / r.sum_V);
    CHECK(mean > 1e-4);
    CHECK(zigzag < 0.05 * mean);
    CHECK(std::abs(r.sum_V_removed / r.sum_V - 1) <= 1e-3);
    // the case's defaults are the solver's
    CHECK(w.delta == io::ObjectiveSpec{}.delta);
    CHECK(w.axial_smoothing == io::ObjectiveSpec{}.axial_smoothing);
}
