// Wear volumes (4.19), time scaling (4.5.1) and the calibration of one constant rate
// (docs/physics.md §6).
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener
#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"
#include "millwear/wear/volumes.hpp"

#include <catch2/catch.hpp>

#include "../optimise/petsc_listener.hpp"
#include "../optimise/profiles.hpp"
#include <numeric>

using namespace mw;
using namespace mw::wear;

TEST_CASE("wear volumes are W (a_i E_i + a_a E_a) per cell", "[wear]") {
    const std::vector<Real> ei{1.0, 2.0, 0.0, 4.0}, ea{10.0, 0.0, 3.0, 1.0};
    const EnergyWeights w{0.64, 1.0}; // Valderrama
    const auto V = wear_volumes(ei, ea, w, 2e-9);
    REQUIRE(V.size() == 4);
    CHECK(V[0] == Approx(2e-9 * (0.64 + 10)));
    CHECK(V[1] == Approx(2e-9 * 1.28));
    CHECK(V[2] == Approx(2e-9 * 3));
    CHECK(V[3] == Approx(2e-9 * (2.56 + 1)));
    const auto e = weighted_energy(ei, ea, EnergyWeights{1.0, 0.1}); // Eskom
    CHECK(e[0] == Approx(2.0));
    CHECK(e[2] == Approx(0.3));
}

TEST_CASE("flank energies wear the end cells of their axial cell", "[wear][flank]") {
    // 3 cells around the profile, 2 along z; leading flank 5 and 7 J, trailing 0 and 2 J.
    const std::vector<Real> cells{1, 2, 3, 4, 5, 6}, flanks{5, 7, 0, 2};
    const auto e = with_flank_energies(cells, flanks, 3, 2);
    CHECK(e == std::vector<Real>{6, 9, 3, 4, 5, 8});
    CHECK(with_flank_energies(cells, {}, 3, 2) == cells); // a lifter without flanks
    const std::vector<Real> three{1, 2, 3}, neg{1, -1, 0, 0};
    CHECK_THROWS_WITH(with_flank_energies(cells, three, 3, 2), Catch::Contains("flank_energy"));
    CHECK_THROWS_WITH(with_flank_energies(cells, neg, 3, 2), Catch::Contains("flank_energy"));
    CHECK_THROWS_AS(with_flank_energies(cells, flanks, 2, 2), InputError);
}

TEST_CASE("bad energies, weights and rates throw InputError naming the key", "[wear]") {
    const std::vector<Real> ok{1.0, 2.0}, shorter{1.0}, neg{1.0, -2.0};
    CHECK_THROWS_WITH(wear_volumes(ok, shorter, {}, 1.0), Catch::Contains("abrasion_energy"));
    CHECK_THROWS_WITH(wear_volumes(neg, ok, {}, 1.0), Catch::Contains("impact_energy"));
    CHECK_THROWS_WITH(wear_volumes(ok, ok, {-1.0, 1.0}, 1.0), Catch::Contains("wear.a_impact"));
    CHECK_THROWS_WITH(wear_volumes(ok, ok, {}, -1.0), Catch::Contains("wear.rate"));
    CHECK_THROWS_AS(time_scaled_rate(1e-12, 600, 0), InputError);
    const std::vector<Real> s{0.0, 0.01}, y{0.01, 0.01};
    CHECK_THROWS_WITH(calibrate_rate_for_area(s, y, ok, ok, {}, 0.05, 1.5, 8),
                      Catch::Contains("(0, 1]"));
    CHECK_THROWS_WITH(calibrate_rate_for_area(s, y, ok, ok, {}, 0.05, 0.3, 0),
                      Catch::Contains("wear.steps"));
    const std::vector<Real> zero{0.0, 0.0};
    CHECK_THROWS_AS(calibrate_rate_for_volume(1.0, zero, zero, {}, 0.3, 2), InputError);
}

TEST_CASE("time scaling: W_sim = W_real T_real / T_window", "[wear]") {
    // Valderrama (Table 6.3): one simulated revolution (0.9927 s) stands for 10 min of test.
    const Real T_window = 0.9927, T_real = 600.0;
    CHECK(time_scaled_rate(3e-13, T_real, T_window) == Approx(3e-13 * 604.412).epsilon(1e-5));
    CHECK(time_scaled_rate(1.0, 2.0, 4.0) == Approx(0.5));
}

TEST_CASE("profile area and grid volume by the trapezoid rule", "[wear]") {
    const std::vector<Real> s{0.0, 0.01, 0.03}, y{0.02, 0.04, 0.0};
    CHECK(profile_area(s, y) == Approx(0.5 * 0.06 * 0.01 + 0.5 * 0.04 * 0.02));
    const std::vector<Real> z{0.0, 0.5};
    std::vector<Real> g; // y(i, j) = y_i for both j
    for (Real v : y) g.insert(g.end(), {v, v});
    CHECK(grid_volume(s, z, g) == Approx(profile_area(s, y) * 0.5));
}

TEST_CASE("calibrated rate: 8 steps of the first step's volume remove 38.5 % of the area",
          "[wear][optimise]") {
    // The thesis' Lethabo calibration: one constant W reaching 38.5 % in 8 steps. Energies with
    // more impact at the leading edge; each step re-solves S^2 with V = W E (constant energies).
    auto p = test::lethabo_wave(0.05);
    const std::size_t n = p.s.size() - 1;
    std::vector<Real> ei(n), ea(n);
    for (std::size_t i = 0; i < n; ++i) {
        ei[i] = 100.0 * (1.5 - static_cast<Real>(i) / n);
        ea[i] = 300.0 * (1.0 + 0.3 * std::sin(static_cast<Real>(i)));
    }
    const EnergyWeights w{1.0, 0.1};
    const Real f = 0.385;
    const int steps = 8;
    const Real W = calibrate_rate_for_area(p.s, p.y, ei, ea, w, p.length_L, f, steps);
    const auto V = wear_volumes(ei, ea, w, W);
    const Real a0 = profile_area(p.s, p.y);
    CHECK(std::accumulate(V.begin(), V.end(), 0.0) * steps == Approx(f * a0 * p.length_L));
    optimise::Weights ow; // thesis weights, hard bound y' <= y
    for (int k = 0; k < steps; ++k) {
        const auto r = optimise::solve_2d(p, V, ow, -1.0);
        REQUIRE(r.converged_reason.find("CONVERGED") != std::string::npos);
        p.y = r.y_new;
    }
    const Real lost = 1 - profile_area(p.s, p.y) / a0;
    WARN("area lost after " << steps << " calibrated steps: " << 100 * lost << " %");
    CHECK(lost == Approx(f).epsilon(0.01));
    // Per volume: the same constant for a 3D grid with the same energies along z.
    const std::vector<Real> z{0.0, 0.05};
    std::vector<Real> g;
    const auto p0 = test::lethabo_wave(0.05);
    for (Real v : p0.y) g.insert(g.end(), {v, v});
    const Real Wv = calibrate_rate_for_volume(grid_volume(p0.s, z, g), ei, ea, w, f, steps);
    CHECK(Wv == Approx(W).epsilon(1e-12));
}
