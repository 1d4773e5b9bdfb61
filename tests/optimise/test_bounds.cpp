// Per-node lower bounds of the profile update (end nodes on the shell, interior nodes down to a
// negative y_min), the Lethabo full-length 3D grid (43 x 21 nodes over 5.79 m) conserving the
// volume, and what the fixed-node rule does with enforced coplanarity.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (petsc_listener.hpp)
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "petsc_listener.hpp"
#include "profiles.hpp"
#include <algorithm>
#include <cmath>
#include <limits>

using namespace mw;
using namespace mw::optimise;

namespace {

constexpr Real kNoFloor = -std::numeric_limits<Real>::infinity();

/// Floors of a grid with n1 s nodes and m1 z nodes: 0 (the shell) at i = 0 and i = n, none inside.
std::vector<Real> end_floors(std::size_t n1, std::size_t m1) {
    std::vector<Real> f(n1 * m1, kNoFloor);
    for (std::size_t j = 0; j < m1; ++j) f[j] = f[(n1 - 1) * m1 + j] = 0;
    return f;
}

/// The Lethabo full mill's wear grid: the 43 profile nodes, 20 axial cells over 5.79 m
/// (cases/lethabo/full3d.toml).
Grid3D lethabo_full3d() {
    return test::grid_from(test::lethabo_double_wave(), 20, 5.79 / 20);
}

} // namespace

TEST_CASE("2D: end nodes stay on the shell while interior nodes wear below 0",
          "[optimise][bounds]") {
    auto p = test::lethabo_double_wave(0.05);
    // 12 mm of wear (18 mm at the leading edge): more than the 10 mm end nodes and the 0 mm valley
    // have, less than the 30 mm of backing.
    const auto V = test::noisy_volumes(p, 0.012, 0.3, 5);
    const Real y_min = -0.03;
    p.y_floor.assign(p.y.size(), kNoFloor);
    p.y_floor.front() = p.y_floor.back() = 0;
    const auto r = solve_2d(p, V, Weights{}, y_min);
    INFO(r.converged_reason << ", V " << r.sum_V << ", V' " << r.sum_V_removed);
    CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    CHECK(r.y_new.front() >= -1e-12);
    CHECK(r.y_new.back() >= -1e-12);
    CHECK(r.y_new.front() <= 1e-9); // the leading edge wants more: it sits on the shell
    CHECK(std::find(r.nodes_at_floor.begin(), r.nodes_at_floor.end(), 0) != r.nodes_at_floor.end());
    CHECK(r.y_new[21] < -0.005); // the valley node goes below the reference line
    for (std::size_t i = 0; i < p.y.size(); ++i) CHECK(r.y_new[i] >= y_min - 1e-12);
    CHECK(r.nodes_at_y_min.empty());
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    // Without floors the end nodes would go below the shell.
    p.y_floor.clear();
    const auto free = solve_2d(p, V, Weights{}, y_min);
    CHECK(free.y_new.front() < -1e-3);
}

TEST_CASE("3D: per-node floors hold the end nodes of every z column", "[optimise][bounds]") {
    auto g = test::grid_from(test::lethabo_double_wave(), 4, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.012, 0.3, 6);
    const std::size_t n1 = g.s_nodes.size(), m1 = g.z_nodes.size();
    g.y_floor = end_floors(n1, m1);
    const auto r = solve_3d(MPI_COMM_WORLD, g, V, Weights{}, -0.03);
    INFO(r.converged_reason << ", V " << r.sum_V << ", V' " << r.sum_V_removed);
    CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    for (std::size_t j = 0; j < m1; ++j) {
        CHECK(r.y_new[j] >= -1e-12);
        CHECK(r.y_new[(n1 - 1) * m1 + j] >= -1e-12);
        CHECK(r.y_new[21 * m1 + j] < -0.005);
    }
    CHECK(!r.nodes_at_floor.empty());
    CHECK(r.max_coplanarity_residual <= 1e-9);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
}

TEST_CASE("A floor must be one number per node", "[optimise][bounds]") {
    auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.3, 5);
    p.y_floor = {0, 0};
    CHECK_THROWS_AS(solve_2d(p, V, Weights{}, -0.03), InputError);
    p.y_floor.assign(p.y.size(), std::nan(""));
    CHECK_THROWS_AS(solve_2d(p, V, Weights{}, -0.03), InputError);
}

TEST_CASE("Lethabo full3d grid: sum V' = sum V within 1 % with the thesis weights",
          "[optimise][bounds][mpi]") {
    auto g = lethabo_full3d();
    const std::size_t n1 = g.s_nodes.size(), m1 = g.z_nodes.size();
    g.y_floor = end_floors(n1, m1);
    // One wear step of the 8 of the slice case: about 1.4 mm (38.5 % of 120 cm^2 / 8 over
    // 42.2 cm), more at the leading edge, an axial trend and 50 % noise.
    const auto V = test::noisy_volumes_3d(g, 0.0014, 0.5, 7);
    const auto r = solve_3d(MPI_COMM_WORLD, g, V, Weights{}, -0.03);
    WARN("Lethabo full3d grid: " << r.converged_reason << ", " << r.iterations
                                 << " Newton iterations, V " << r.sum_V << " m^3, V' "
                                 << r.sum_V_removed << " m^3, residual "
                                 << r.max_coplanarity_residual << " m");
    CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    CHECK(r.max_coplanarity_residual <= 1e-9);
    CHECK(r.fixed_nodes == 0);
    // Per cell the fit follows V within the smoothing: the axial profile of V' tracks the trend.
    const std::size_t n = n1 - 1, m = m1 - 1;
    Real first = 0, last = 0;
    for (std::size_t i = 0; i < n; ++i) first += r.removed[i * m], last += r.removed[i * m + m - 1];
    CHECK(last > 1.2 * first); // V grows by 0.8 -> 1.2 along z
}

TEST_CASE("Lethabo full3d grid: a valley node fixed at y_min = 0 makes the update uniform in z",
          "[optimise][bounds]") {
    // The cause of the small 3D removal measured with y_min = 0: the valley node (h = 0) starts on
    // its bound, so y'(21, j) = y(21, j) for every j; with enforced coplanarity y' - y = a_i + b_j,
    // hence b_j = -a_21 for all j: one worn profile for the whole mill, fitted to the mean of V.
    const auto g = lethabo_full3d();
    const auto V = test::noisy_volumes_3d(g, 0.0014, 0.5, 7);
    Weights w;
    w.conserve_volume = false; // S^2 alone: the held valley costs volume
    const auto r = solve_3d(MPI_COMM_SELF, g, V, w, 0.0);
    const std::size_t n1 = g.s_nodes.size(), m1 = g.z_nodes.size();
    Real spread = 0;
    for (std::size_t i = 0; i < n1; ++i)
        for (std::size_t j = 1; j < m1; ++j)
            spread = std::max(spread, std::abs((r.y_new[i * m1 + j] - g.y[i * m1 + j]) -
                                               (r.y_new[i * m1] - g.y[i * m1])));
    CHECK(spread <= 1e-7); // m, against about 1e-3 m of wear (coplanarity holds to 1e-10 per cell)
    CHECK(r.sum_V_removed < 0.99 * r.sum_V);
    // With the volume constraint (default) the same uniform profile removes sum V.
    const auto rc = solve_3d(MPI_COMM_SELF, g, V, Weights{}, 0.0);
    CHECK(rc.volume_conserved);
    CHECK(std::abs(rc.sum_V_removed - rc.sum_V) <= 1e-3 * rc.sum_V);
}

TEST_CASE("Enforced coplanarity: an unworn row and column of cells fix the whole lifter",
          "[optimise][bounds]") {
    // The tiny CI variant of full3d (300 balls over 5.79 m) left 795 of 840 cells without energy;
    // the fixed nodes then admit only y' = y (a_i + b_j = 0 on a connected set). Reported through
    // fixed_nodes; the penalty form still removes most of V.
    auto g = lethabo_full3d();
    const std::size_t n1 = g.s_nodes.size(), m1 = g.z_nodes.size(), n = n1 - 1, m = m1 - 1;
    g.y_floor = end_floors(n1, m1);
    auto V = test::noisy_volumes_3d(g, 0.0014, 0.5, 7);
    for (std::size_t j = 0; j < m; ++j) V[30 * m + j] = V[31 * m + j] = 0; // row of nodes 31
    for (std::size_t i = 0; i < n; ++i) V[i * m + 9] = V[i * m + 10] = 0;  // column of nodes 10
    const auto r = solve_3d(MPI_COMM_SELF, g, V, Weights{}, -0.03);
    CHECK(r.fixed_nodes == static_cast<int>(n1 + m1 - 1));
    CHECK(r.sum_V_removed < 1e-6 * r.sum_V);
    Weights pen;
    pen.coplanarity = Coplanarity::penalty;
    pen.coplanarity_weight = 1e2;
    const auto rp = solve_3d(MPI_COMM_SELF, g, V, pen, -0.03);
    CHECK(rp.sum_V_removed > 0.9 * rp.sum_V);
}
