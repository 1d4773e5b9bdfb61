// TAO solutions of S^2: the behaviours of the thesis' Figs. 4.11-4.13, volume conservation,
// bounds, fixed nodes, coplanarity and the distributed 3D solve (run on 1 and 2 ranks).
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (petsc_listener.hpp)
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <Eigen/Dense>
#include <catch2/catch.hpp>
#include <mpi.h>

#include "petsc_listener.hpp"
#include "profiles.hpp"
#include <algorithm>
#include <cmath>

using namespace mw;
using namespace mw::optimise;

namespace {

/// Sum of squared slope changes of a profile (its "waviness").
Real roughness(const std::vector<Real>& s, const std::vector<Real>& y) {
    Real r = 0;
    for (std::size_t i = 0; i + 2 < s.size(); ++i) {
        const Real e =
            (y[i + 2] - y[i + 1]) / (s[i + 2] - s[i + 1]) - (y[i + 1] - y[i]) / (s[i + 1] - s[i]);
        r += e * e;
    }
    return r;
}

/// Max |residual| of the least-squares polynomial of `degree` through (s, y).
Real fit_residual(const std::vector<Real>& s, const std::vector<Real>& y, int degree) {
    const auto n = static_cast<Eigen::Index>(s.size());
    Eigen::MatrixXd A(n, degree + 1);
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) {
        for (int d = 0; d <= degree; ++d) A(i, d) = std::pow(s[i], d);
        b(i) = y[i];
    }
    const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
    return (A * c - b).cwiseAbs().maxCoeff();
}

Weights thesis_weights() {
    Weights w;             // lambda 10, alpha 0, beta 1000, delta 10, gamma 0, enforce, bound
    w.axial_smoothing = 0; // the thesis' weights (docs/wear.md)
    return w;
}

constexpr Real kNoYmin = -1.0;

} // namespace

TEST_CASE("2D thesis-like update conserves volume and respects the bounds", "[optimise][solve]") {
    const auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.5, 21);
    const auto r = solve_2d(p, V, thesis_weights(), kNoYmin);
    INFO(r.converged_reason << " it " << r.iterations << " sumV " << r.sum_V << " sumV' "
                            << r.sum_V_removed);
    CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    for (std::size_t i = 0; i < p.y.size(); ++i) CHECK(r.y_new[i] <= p.y[i] + 1e-12);
    CHECK(r.nodes_at_y_min.empty());
    CHECK(r.s2 == Approx(r.term_volume + r.term_lambda + r.term_alpha).epsilon(1e-12));
    Real sum = 0;
    for (Real v : r.removed) sum += v;
    CHECK(sum == Approx(r.sum_V_removed));
}

TEST_CASE("Fig. 4.11: beta = 0 with the penalty form lets y' rise above y", "[optimise][solve]") {
    // Wear concentrated on the front (s < 15 cm): the smoothing term then lifts the concave tail
    // of the profile unless something forbids y' > y.
    const auto p = test::lethabo_wave(0.05);
    auto V = test::noisy_volumes(p, 0.004, 0.5, 5);
    for (std::size_t i = 15; i < V.size(); ++i) V[i] *= 0.02;
    Weights w = thesis_weights();
    w.negative_wear = NegativeWear::penalty;
    w.beta = 0;
    const auto free = solve_2d(p, V, w, kNoYmin);
    Real rise = 0;
    for (std::size_t i = 0; i < p.y.size(); ++i) rise = std::max(rise, free.y_new[i] - p.y[i]);
    WARN("beta = 0: largest rise of y' above y = " << rise << " m");
    CHECK(rise > 1e-4);
    w.beta = 1000; // the thesis' value: exp(1000 (y' - y)/cm) forbids any visible rise
    const auto pen = solve_2d(p, V, w, kNoYmin);
    Real rise2 = 0;
    for (std::size_t i = 0; i < p.y.size(); ++i) rise2 = std::max(rise2, pen.y_new[i] - p.y[i]);
    CHECK(rise2 < 1e-5);
    const auto bound = solve_2d(p, V, thesis_weights(), kNoYmin);
    for (std::size_t i = 0; i < p.y.size(); ++i) CHECK(bound.y_new[i] <= p.y[i]);
}

TEST_CASE("Figs. 4.12-4.13: lambda controls the smoothness of the worn profile",
          "[optimise][solve]") {
    // L = 5 mm: the one-ball slice of the thesis' Valderrama runs (docs/validation.md §2).
    const auto p = test::lethabo_wave(0.005);
    const auto V = test::noisy_volumes(p, 0.006, 0.8, 13);
    auto solve_lambda = [&](Real lambda) {
        Weights w = thesis_weights();
        w.lambda = lambda;
        // the thesis' figures are of S^2 alone: a large lambda removes more than V (a straight
        // line under the wave), which the volume constraint would not allow
        w.conserve_volume = false;
        return solve_2d(p, V, w, kNoYmin);
    };
    const auto r0 = solve_lambda(0), r10 = solve_lambda(10), r500 = solve_lambda(500),
               r1e6 = solve_lambda(1e6);
    const Real h = *std::max_element(p.y.begin(), p.y.end());
    const Real w0 = roughness(p.s, r0.y_new), w10 = roughness(p.s, r10.y_new),
               w500 = roughness(p.s, r500.y_new);
    const Real q0 = fit_residual(p.s, r0.y_new, 2), q500 = fit_residual(p.s, r500.y_new, 2);
    const Real l1e6 = fit_residual(p.s, r1e6.y_new, 1), l500 = fit_residual(p.s, r500.y_new, 1);
    WARN("roughness: lambda 0 " << w0 << ", 10 " << w10 << ", 500 " << w500
                                << "; quadratic-fit residual lambda 0 " << q0 << " m, 500 " << q500
                                << " m; line-fit residual lambda 500 " << l500 << " m, 1e6 " << l1e6
                                << " m (height " << h << " m)");
    // lambda = 0: the noise of V stays in the profile as waves; lambda = 10 smooths them.
    CHECK(w0 > 3 * w10);
    // lambda = 500: a near parabola (quadratic fit good, a line is not).
    CHECK(q500 < 0.02 * h);
    CHECK(q500 < 0.25 * q0);
    CHECK(l500 > 3 * q500);
    // lambda = 1e6: a straight line within 1e-3 of the lifter height.
    CHECK(l1e6 < 1e-3 * h);
}

TEST_CASE("Large alpha keeps the initial slopes", "[optimise][solve]") {
    const auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.8, 3);
    auto max_slope_change = [&](const std::vector<Real>& y) {
        Real e = 0;
        for (std::size_t i = 0; i + 1 < p.s.size(); ++i) {
            const Real ds = p.s[i + 1] - p.s[i];
            e = std::max(e, std::abs((y[i + 1] - y[i]) / ds - (p.y[i + 1] - p.y[i]) / ds));
        }
        return e;
    };
    Weights w = thesis_weights();
    w.lambda = 0;
    const Real free = max_slope_change(solve_2d(p, V, w, kNoYmin).y_new);
    w.alpha = 1e5;
    const Real kept = max_slope_change(solve_2d(p, V, w, kNoYmin).y_new);
    WARN("max slope change: alpha = 0 " << free << ", alpha = 1e5 " << kept);
    CHECK(kept < 0.01 * free);
    CHECK(kept < 1e-3);
}

TEST_CASE("Radial discretisation: volume conserved, nodes move towards the pivot",
          "[optimise][solve]") {
    auto p = test::lethabo_wave(0.05);
    p.disc = Discretisation::radial;
    p.pivot_s = 0.105;
    p.pivot_h = -0.30;
    const auto V = test::noisy_volumes(p, 0.004, 0.3, 8);
    const auto r = solve_2d(p, V, thesis_weights(), kNoYmin);
    INFO(r.converged_reason);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    // Cross-check V' with the shoelace area of the moved polygon (pivot, P_i, P_i+1).
    Real sum = 0;
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i) {
        auto X = [&](std::size_t k, Real yy) {
            return p.pivot_s + (yy - p.pivot_h) * (p.pivot_s - p.s[k]) / (p.pivot_h - p.y[k]);
        };
        auto tri = [&](Real xa, Real ya, Real xb, Real yb) {
            return 0.5 * std::abs((xa - p.pivot_s) * (yb - p.pivot_h) -
                                  (xb - p.pivot_s) * (ya - p.pivot_h));
        };
        sum += (tri(p.s[i], p.y[i], p.s[i + 1], p.y[i + 1]) -
                tri(X(i, r.y_new[i]), r.y_new[i], X(i + 1, r.y_new[i + 1]), r.y_new[i + 1])) *
               p.length_L;
    }
    CHECK(sum == Approx(r.sum_V_removed).epsilon(1e-9));
}

TEST_CASE("2D: nodes without energy stay put, y_min is reached and reported", "[optimise][solve]") {
    const auto p = test::lethabo_wave(0.05);
    auto V = test::noisy_volumes(p, 0.01, 0.2, 4);
    for (std::size_t i = 15; i < V.size(); ++i) V[i] = 0; // no energy behind s = 15 cm
    const Real y_min = 0.03;
    const auto r = solve_2d(p, V, thesis_weights(), y_min);
    for (std::size_t i = 16; i < p.y.size(); ++i) CHECK(r.y_new[i] == p.y[i]);
    CHECK(!r.nodes_at_y_min.empty());
    for (int k : r.nodes_at_y_min) CHECK(r.y_new[k] <= y_min + 1e-9);
    for (std::size_t i = 0; i < p.y.size(); ++i)
        CHECK(r.y_new[i] >= std::min(y_min, p.y[i]) - 1e-12);
}

TEST_CASE("fixed nodes: 'thesis' holds both nodes of a cell without volume, 'isolated' only a "
          "node whose cells all have none",
          "[optimise][solve][fixed]") {
    const auto p = test::lethabo_wave(0.05);
    auto V = test::noisy_volumes(p, 0.004, 0.3, 8);
    V[10] = 0; // the cell between nodes 10 and 11
    V[0] = 0;  // the first cell: node 0 has no other
    Weights w = thesis_weights();
    w.fixed_nodes = FixedNodes::isolated;
    const auto iso = solve_2d(p, V, w, kNoYmin);
    w.fixed_nodes = FixedNodes::thesis;
    const auto th = solve_2d(p, V, w, kNoYmin);
    CHECK(iso.converged);
    CHECK(th.converged);
    CHECK(iso.fixed_nodes == 1); // node 0
    CHECK(iso.y_new[0] == p.y[0]);
    CHECK(iso.y_new[1] < p.y[1]);
    CHECK(iso.y_new[10] < p.y[10]);
    CHECK(iso.y_new[11] < p.y[11]);
    CHECK(th.fixed_nodes == 4); // nodes 0, 1, 10, 11
    for (int i : {0, 1, 10, 11}) CHECK(th.y_new[static_cast<std::size_t>(i)] == p.y[i]);
    CHECK(th.y_new[2] < p.y[2]);

    // 3D: one cell without volume holds its four corners (thesis) or nothing (isolated); a 2 x 2
    // block of them holds nine nodes or only its centre.
    const auto g = test::grid_from(test::coarse_wave(0.05), 4, 0.05);
    const std::size_t m = 4, m1 = 5;
    auto V3 = test::noisy_volumes_3d(g, 0.004, 0.3, 9);
    V3[2 * m + 1] = 0;
    for (std::size_t i : {6u, 7u})
        for (std::size_t j : {1u, 2u}) V3[i * m + j] = 0;
    Weights w3 = thesis_weights();
    w3.coplanarity = Coplanarity::off;
    w3.fixed_nodes = FixedNodes::isolated;
    const auto iso3 = solve_3d(MPI_COMM_WORLD, g, V3, w3, kNoYmin);
    w3.fixed_nodes = FixedNodes::thesis;
    const auto th3 = solve_3d(MPI_COMM_WORLD, g, V3, w3, kNoYmin);
    CHECK(iso3.fixed_nodes == 1);
    CHECK(iso3.y_new[7 * m1 + 2] == g.y[7 * m1 + 2]);
    CHECK(iso3.y_new[2 * m1 + 1] < g.y[2 * m1 + 1]);
    CHECK(th3.fixed_nodes == 4 + 9);
    for (std::size_t i : {2u, 3u})
        for (std::size_t j : {1u, 2u}) CHECK(th3.y_new[i * m1 + j] == g.y[i * m1 + j]);
    for (std::size_t i : {6u, 7u, 8u})
        for (std::size_t j : {1u, 2u, 3u}) CHECK(th3.y_new[i * m1 + j] == g.y[i * m1 + j]);
}

TEST_CASE("every solve says whether it converged; an iteration cap of 1 is flagged",
          "[optimise][solve][convergence]") {
    const auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.5, 21);
    const auto ok = solve_2d(p, V, thesis_weights(), kNoYmin);
    CHECK(ok.converged);
    CHECK(ok.tao_reason > 0);
    const auto capped = solve_2d(p, V, thesis_weights(), kNoYmin, "-tao_max_it 1");
    INFO("2D capped: " << capped.converged_reason);
    CHECK(!capped.converged);
    CHECK(capped.tao_reason < 0);
    CHECK(capped.iterations == 1);
    CHECK(capped.converged_reason.find("DIVERGED_MAXITS") != std::string::npos);

    const auto g = test::grid_from(test::coarse_wave(0.05), 4, 0.05);
    const auto V3 = test::noisy_volumes_3d(g, 0.004, 0.5, 31);
    const auto ok3 = solve_3d(MPI_COMM_WORLD, g, V3, thesis_weights(), kNoYmin);
    CHECK(ok3.converged);
    CHECK(ok3.multiplier_rounds > 0);
    CHECK(ok3.max_coplanarity_residual <= 1e-9);
    // One solve capped at one Newton step (coplanarity off). With enforced coplanarity each
    // warm-started round needs a single Newton step, so the cap does not stop the multipliers.
    Weights off = thesis_weights();
    off.coplanarity = Coplanarity::off;
    off.conserve_volume = false; // one solve: no multiplier rounds
    const auto capped3 = solve_3d(MPI_COMM_WORLD, g, V3, off, kNoYmin, "-tao_max_it 1");
    INFO("3D capped: " << capped3.converged_reason);
    CHECK(!capped3.converged);
    CHECK(capped3.tao_reason < 0);
    CHECK(solve_3d(MPI_COMM_WORLD, g, V3, off, kNoYmin).converged);
}

namespace {
void check_enforced(const Grid3D& g, const SolveReport& r, bool converged = true) {
    if (converged) CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    CHECK(r.max_coplanarity_residual <= 1e-9);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    for (std::size_t k = 0; k < g.y.size(); ++k) CHECK(r.y_new[k] <= g.y[k] + 1e-12);
    // Enforced coplanarity makes the update additively separable: y' - y = a_i + b_j.
    const std::size_t m1 = g.z_nodes.size();
    Real sep = 0;
    for (std::size_t i = 0; i + 1 < g.s_nodes.size(); ++i)
        for (std::size_t j = 0; j + 1 < m1; ++j) {
            auto d = [&](std::size_t a, std::size_t b) {
                return r.y_new[a * m1 + b] - g.y[a * m1 + b];
            };
            sep = std::max(sep, std::abs(d(i, j) - d(i + 1, j) - d(i, j + 1) + d(i + 1, j + 1)));
        }
    CHECK(sep <= 1e-9);
}
} // namespace

TEST_CASE("3D: coplanarity enforced, same on 1 and 2 ranks", "[optimise][solve][mpi]") {
    const auto p = test::lethabo_wave(0.05);
    const auto g = test::grid_from(p, 8, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.004, 0.5, 31);
    const auto dist = solve_3d(MPI_COMM_WORLD, g, V, thesis_weights(), kNoYmin);
    const auto serial = solve_3d(MPI_COMM_SELF, g, V, thesis_weights(), kNoYmin);
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    Real diff = 0;
    for (std::size_t k = 0; k < g.y.size(); ++k)
        diff = std::max(diff, std::abs(dist.y_new[k] - serial.y_new[k]));
    WARN("3D enforce, ranks " << size << ": " << dist.converged_reason << ", " << dist.iterations
                              << " Newton iterations, residual " << dist.max_coplanarity_residual
                              << " m, (V'-V)/V = " << (dist.sum_V_removed - dist.sum_V) / dist.sum_V
                              << ", max |y'(distributed) - y'(serial)| = " << diff << " m");
    check_enforced(g, dist);
    CHECK(diff <= 1e-8);
}

TEST_CASE("3D: coplanarity enforced by TAOALMM gives the same profile", "[optimise][solve]") {
    const auto p = test::coarse_wave(0.05);
    const auto g = test::grid_from(p, 4, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.004, 0.5, 31);
    Weights w = thesis_weights();
    w.conserve_volume = false; // TAOALMM has no volume constraint
    const auto mult = solve_3d(MPI_COMM_SELF, g, V, w, kNoYmin);
    w.enforce_method = Weights::Enforce::almm;
    const auto almm = solve_3d(MPI_COMM_SELF, g, V, w, kNoYmin);
    WARN("ALMM: " << almm.converged_reason << " in " << almm.iterations << " iterations, residual "
                  << almm.max_coplanarity_residual << " m");
    check_enforced(g, almm, false); // ALMM may stop on its evaluation budget, feasible anyway
    check_enforced(g, mult);
    Real diff = 0;
    for (std::size_t k = 0; k < g.y.size(); ++k)
        diff = std::max(diff, std::abs(almm.y_new[k] - mult.y_new[k]));
    WARN("max |y'(ALMM) - y'(multipliers)| = " << diff << " m");
    CHECK(diff <= 1e-6);
}

TEST_CASE("3D: the distributed solve equals the serial one (1 and 2 ranks)",
          "[optimise][solve][mpi]") {
    const auto p = test::lethabo_wave(0.05);
    const auto g = test::grid_from(p, 7, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.004, 0.5, 31);
    Weights w = thesis_weights();
    w.coplanarity = Coplanarity::off;
    w.gamma = 1;
    w.alpha = 0.5;
    for (Real y_min : {kNoYmin, 0.035}) {
        const auto dist = solve_3d(MPI_COMM_WORLD, g, V, w, y_min);
        const auto serial = solve_3d(MPI_COMM_SELF, g, V, w, y_min);
        CHECK(dist.converged_reason.find("CONVERGED") != std::string::npos);
        Real diff = 0;
        for (std::size_t k = 0; k < g.y.size(); ++k) {
            diff = std::max(diff, std::abs(dist.y_new[k] - serial.y_new[k]));
            CHECK(dist.y_new[k] <= g.y[k] + 1e-12);
            CHECK(dist.y_new[k] >= std::min(y_min, g.y[k]) - 1e-12);
        }
        int size = 1;
        MPI_Comm_size(MPI_COMM_WORLD, &size);
        WARN("ranks " << size << ", y_min " << y_min << ": " << dist.converged_reason << " in "
                      << dist.iterations
                      << " iterations; max |y'(distributed) - y'(serial)| = " << diff << " m");
        CHECK(diff <= 1e-8);
        CHECK(dist.s2 == Approx(serial.s2).epsilon(1e-10));
        if (y_min > 0) { // the backing stops the wear: less is removed than predicted
            CHECK(dist.sum_V_removed < dist.sum_V);
            CHECK(!dist.nodes_at_y_min.empty());
            CHECK(dist.nodes_at_y_min == serial.nodes_at_y_min);
            for (int k : dist.nodes_at_y_min) CHECK(dist.y_new[k] <= y_min + 1e-9);
        } else {
            CHECK(std::abs(dist.sum_V_removed - dist.sum_V) <= 0.01 * dist.sum_V);
            CHECK(dist.nodes_at_y_min.empty());
        }
    }
}

TEST_CASE("3D: penalty coplanarity shrinks the residual that `off` leaves", "[optimise][solve]") {
    const auto p = test::coarse_wave(0.05);
    const auto g = test::grid_from(p, 4, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.004, 0.8, 2);
    Weights w = thesis_weights();
    w.coplanarity = Coplanarity::off;
    const auto off = solve_3d(MPI_COMM_SELF, g, V, w, kNoYmin);
    w.coplanarity = Coplanarity::penalty;
    w.coplanarity_weight = 1e4;
    const auto pen = solve_3d(MPI_COMM_SELF, g, V, w, kNoYmin);
    WARN("coplanarity residual: off " << off.max_coplanarity_residual << " m, penalty(1e4) "
                                      << pen.max_coplanarity_residual << " m");
    CHECK(off.max_coplanarity_residual > 1e-4);
    CHECK(pen.max_coplanarity_residual < 0.05 * off.max_coplanarity_residual);
    CHECK(pen.term_coplanarity > 0);
    CHECK(off.term_coplanarity == 0);
}

TEST_CASE("3D radial: volume conserved, coplanar, and the vertical limit",
          "[optimise][solve][mpi]") {
    const auto p = test::coarse_wave(0.05);
    auto g = test::grid_from(p, 6, 0.05);
    const auto V = test::noisy_volumes_3d(g, 0.004, 0.5, 41);
    g.disc = Discretisation::radial;
    g.pivot_s = 0.1; // under the middle of the wave, 10 cm below the shell
    g.pivot_h = -0.1;
    const auto r = solve_3d(MPI_COMM_WORLD, g, V, thesis_weights(), kNoYmin);
    WARN("3D radial enforce: " << r.converged_reason << ", " << r.iterations
                               << " Newton iterations, residual " << r.max_coplanarity_residual
                               << " m, (V'-V)/V = " << (r.sum_V_removed - r.sum_V) / r.sum_V);
    CHECK(r.converged_reason.find("CONVERGED") != std::string::npos);
    CHECK(r.max_coplanarity_residual <= 1e-9);
    CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.01 * r.sum_V);
    for (std::size_t k = 0; k < g.y.size(); ++k) CHECK(r.y_new[k] <= g.y[k] + 1e-12);
    // The nodes really move in s: the first column's s' differs from s by (y' - y) k.
    const Real k0 = (g.pivot_s - g.s_nodes[0]) / (g.pivot_h - g.y[0]);
    CHECK(std::abs((r.y_new[0] - g.y[0]) * k0) > 1e-5);
    // A pivot 1 km below the shell moves the nodes (almost) vertically: the vertical solution.
    Grid3D far = g;
    far.pivot_h = -1000;
    Grid3D vert = g;
    vert.disc = Discretisation::vertical;
    const auto rf = solve_3d(MPI_COMM_WORLD, far, V, thesis_weights(), kNoYmin);
    const auto rv = solve_3d(MPI_COMM_WORLD, vert, V, thesis_weights(), kNoYmin);
    Real diff = 0;
    for (std::size_t k = 0; k < g.y.size(); ++k)
        diff = std::max(diff, std::abs(rf.y_new[k] - rv.y_new[k]));
    CHECK(diff < 1e-6);
    // The same radial solve on one rank.
    const auto serial = solve_3d(MPI_COMM_SELF, g, V, thesis_weights(), kNoYmin);
    Real d12 = 0;
    for (std::size_t k = 0; k < g.y.size(); ++k)
        d12 = std::max(d12, std::abs(r.y_new[k] - serial.y_new[k]));
    CHECK(d12 <= 1e-8);
}

TEST_CASE("radial: neighbouring nodes never cross, in 2D and 3D", "[optimise][solve][radial]") {
    // The first Lethabo wave, pivot 20 cm below its middle, no smoothing (lambda = 0) and a hot
    // leading edge: unconstrained, the first nodes move past their neighbours in s.
    auto p = test::lethabo_wave(0.05);
    p.disc = Discretisation::radial;
    p.pivot_s = 0.105;
    p.pivot_h = -0.2;
    Weights w = thesis_weights();
    w.lambda = 0;
    w.delta = 0;
    auto moved = [&](const std::vector<Real>& s, const std::vector<Real>& y0, std::size_t k,
                     Real yn) {
        return s[k] + (yn - y0[k]) * (p.pivot_s - s[k]) / (p.pivot_h - y0[k]);
    };
    for (Real depth : {0.005, 0.02}) {
        std::vector<Real> V;
        for (std::size_t i = 0; i + 1 < p.s.size(); ++i)
            V.push_back(depth * (i < 3 ? 3.0 : 0.3) * (p.s[i + 1] - p.s[i]) * p.length_L);
        const auto r = solve_2d(p, V, w, kNoYmin);
        INFO("2D, " << depth << " m: " << r.converged_reason);
        CHECK(r.converged);
        for (std::size_t i = 0; i + 1 < p.s.size(); ++i)
            CHECK(moved(p.s, p.y, i + 1, r.y_new[i + 1]) - moved(p.s, p.y, i, r.y_new[i]) >=
                  0.1 * (p.s[i + 1] - p.s[i]) - 1e-9);
        CHECK(std::abs(r.sum_V_removed - r.sum_V) <= 0.05 * r.sum_V);
    }
    auto g = test::grid_from(p, 3, 0.05);
    g.disc = Discretisation::radial;
    g.pivot_s = p.pivot_s;
    g.pivot_h = p.pivot_h;
    const std::size_t n1 = g.s_nodes.size(), m1 = g.z_nodes.size(), m = m1 - 1;
    std::vector<Real> V3;
    for (std::size_t i = 0; i + 1 < n1; ++i)
        for (std::size_t j = 0; j < m; ++j)
            V3.push_back(0.01 * (i < 3 ? 3.0 : 0.3) * (g.s_nodes[i + 1] - g.s_nodes[i]) * 0.05);
    const auto r3 = solve_3d(MPI_COMM_WORLD, g, V3, w, kNoYmin);
    INFO("3D: " << r3.converged_reason);
    CHECK(r3.converged);
    CHECK(r3.max_coplanarity_residual <= 1e-9);
    std::vector<Real> s0(n1), y0(n1);
    for (std::size_t j = 0; j < m1; ++j) {
        for (std::size_t i = 0; i < n1; ++i) s0[i] = g.s_nodes[i], y0[i] = g.y[i * m1 + j];
        for (std::size_t i = 0; i + 1 < n1; ++i)
            CHECK(moved(s0, y0, i + 1, r3.y_new[(i + 1) * m1 + j]) -
                      moved(s0, y0, i, r3.y_new[i * m1 + j]) >=
                  0.1 * (s0[i + 1] - s0[i]) - 1e-9);
    }
}

TEST_CASE("PetscSession only finalises what it initialised", "[optimise]") {
    CHECK(PetscSession::initialized()); // the run's session (petsc_listener.hpp)
    {
        PetscSession inner(MPI_COMM_SELF, "-tao_max_it 5000");
        CHECK_FALSE(inner.owns());
    }
    CHECK(PetscSession::initialized());
    CHECK_THROWS_AS(solve_2d(test::lethabo_wave(0.05), std::vector<Real>(3, 0.0), Weights{}, 0.0),
                    InputError);
}
