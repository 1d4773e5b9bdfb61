// Analytic gradients of S^2 against central finite differences; signed tetrahedra vs
// Cayley-Menger; the Appendix C cell volume against its closed form.
#include "millwear/core/error.hpp"
#include "millwear/optimise/objective.hpp"

#include <catch2/catch.hpp>

#include "profiles.hpp"
#include <algorithm>
#include <cmath>
#include <random>

using namespace mw;
using namespace mw::optimise;

namespace {

/// max_k |g_k - fd_k| / max_k |fd_k| with central differences of step h (m).
template <class F> Real gradient_error(F&& f, std::vector<Real> x, Real h) {
    std::vector<Real> g(x.size());
    f(x, std::span<Real>(g));
    Real err = 0, scale = 0;
    for (std::size_t k = 0; k < x.size(); ++k) {
        const Real x0 = x[k];
        x[k] = x0 + h;
        const Real fp = f(x, std::span<Real>());
        x[k] = x0 - h;
        const Real fm = f(x, std::span<Real>());
        x[k] = x0;
        const Real fd = (fp - fm) / (2 * h);
        err = std::max(err, std::abs(fd - g[k]));
        scale = std::max(scale, std::abs(fd));
    }
    REQUIRE(scale > 0);
    return err / scale;
}

Weights all_terms(NegativeWear nw) {
    Weights w;
    w.lambda = 7;
    w.alpha = 3;
    w.delta = 5;
    w.gamma = 2;
    w.beta = 2; // per cm: keeps exp(beta (y' - y)) O(1) on the random inputs
    w.negative_wear = nw;
    w.coplanarity = Coplanarity::penalty;
    w.coplanarity_weight = 11;
    return w;
}

} // namespace

TEST_CASE("2D gradients match central differences (vertical and radial)", "[optimise]") {
    std::mt19937 rng(42);
    std::uniform_real_distribution<Real> u(-1, 1);
    for (auto disc : {Discretisation::vertical, Discretisation::radial}) {
        for (int trial = 0; trial < 5; ++trial) {
            auto p = test::lethabo_wave(0.05);
            p.disc = disc;
            p.pivot_s = 0.10;
            p.pivot_h = -0.20;
            for (auto& s : p.s) s += 0.002 * u(rng) * (&s != &p.s.front() && &s != &p.s.back());
            const auto V = test::noisy_volumes(p, 0.004, 0.5, 7 + trial);
            std::vector<Real> y(p.y);
            for (auto& v : y) v -= 0.004 * (1 + u(rng));
            for (auto nw : {NegativeWear::bound, NegativeWear::penalty}) {
                const Weights w = all_terms(nw);
                auto f = [&](const std::vector<Real>& x, std::span<Real> g) {
                    return objective_2d(p, V, w, x, g);
                };
                const Real e = gradient_error(f, y, 1e-7);
                INFO("disc " << static_cast<int>(disc) << " trial " << trial);
                CHECK(e < 1e-6);
            }
        }
    }
}

TEST_CASE("2D gradient error is detected (the check can fail)", "[optimise]") {
    // A wrong gradient (the lambda term's gradient dropped) must exceed the tolerance.
    auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.5, 3);
    Weights w = all_terms(NegativeWear::bound);
    Weights w0 = w;
    w0.lambda = 0;
    std::vector<Real> y(p.y);
    for (auto& v : y) v -= 0.003;
    auto wrong = [&](const std::vector<Real>& x, std::span<Real> g) {
        if (!g.empty()) objective_2d(p, V, w0, x, g);
        return objective_2d(p, V, w, x, {});
    };
    CHECK(gradient_error(wrong, y, 1e-7) > 1e-3);
}

/// Random 7 x 6 node grids (vertical, or radial with a pivot below or above the lifter and moved s
/// positions, as after earlier wear steps): the analytic 3D gradient, every term on, against
/// central differences, for both negative-wear modes.
static void check_3d_gradients(unsigned seed, bool radial) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<Real> u(-1, 1);
    for (int trial = 0; trial < 4; ++trial) {
        Grid3D g;
        if (radial) {
            g.disc = Discretisation::radial;
            g.pivot_s = 0.03 + 0.01 * u(rng);
            g.pivot_h = trial % 2 == 0 ? -0.05 : 0.2;
        }
        for (int i = 0; i <= 6; ++i) g.s_nodes.push_back(0.01 * i + 0.002 * u(rng) * (i % 6 != 0));
        for (int j = 0; j <= 5; ++j) g.z_nodes.push_back(0.03 * j + 0.005 * u(rng) * (j % 5 != 0));
        for (int i = 0; i <= 6; ++i)
            for (int j = 0; j <= 5; ++j) {
                g.y.push_back(0.03 + 0.01 * u(rng));
                if (radial) g.s.push_back(g.s_nodes[i] + 0.001 * u(rng));
            }
        std::vector<Real> V(6 * 5);
        for (auto& v : V) v = 3e-6 * (1 + 0.5 * u(rng));
        std::vector<Real> y(g.y);
        for (auto& v : y) v -= 0.003 * (1 + u(rng));
        for (auto nw : {NegativeWear::bound, NegativeWear::penalty}) {
            const Weights w = all_terms(nw);
            auto f = [&](const std::vector<Real>& x, std::span<Real> gr) {
                return objective_3d(g, V, w, x, gr);
            };
            INFO("trial " << trial);
            CHECK(gradient_error(f, y, 1e-7) < 1e-6);
        }
    }
}

TEST_CASE("3D gradients match central differences, penalty coplanarity included", "[optimise]") {
    check_3d_gradients(5, false);
}

TEST_CASE("3D radial gradients match central differences, penalty coplanarity included",
          "[optimise]") {
    // Nodes move on lines to a pivot below the lifter (docs/physics.md §3).
    check_3d_gradients(9, true);
}

TEST_CASE("3D radial: V' of a cell is the volume between the old and the moved surface",
          "[optimise]") {
    // A flat 1 cm x 1 cm cell lowered by d along lines to a pivot at depth H under its centre: the
    // new top shrinks to (1 - d/(h + H))^2 of the old one, so V' is the frustum between them.
    Grid3D g;
    g.disc = Discretisation::radial;
    g.s_nodes = {0, 0.01};
    g.z_nodes = {0, 0.01};
    g.y = {0.02, 0.02, 0.02, 0.02};
    g.pivot_s = 0.005;
    g.pivot_h = -0.08;
    const Real d = 0.004, H = 0.1; // pivot 0.1 m below the surface
    const std::vector<Real> yn(4, 0.02 - d);
    const Real f = 1 - d / H;
    // Only s moves (z is kept): the new top is 1 cm x f cm; prism-like volume with a linearly
    // shrinking width, d * 1 cm * (1 + f)/2 cm.
    CHECK(removed_volumes_3d(g, yn)[0] == Approx(d * 0.01 * 0.01 * (1 + f) / 2).epsilon(1e-12));
    CHECK(max_coplanarity_residual(g, yn) < 1e-15);
}

TEST_CASE("terms of S^2 are reported separately and sum to S^2", "[optimise]") {
    auto p = test::lethabo_wave(0.05);
    const auto V = test::noisy_volumes(p, 0.004, 0.5, 1);
    std::vector<Real> y(p.y);
    for (auto& v : y) v -= 0.002;
    Terms t;
    const Real f = objective_2d(p, V, all_terms(NegativeWear::penalty), y, {}, &t);
    CHECK(t.volume > 0);
    CHECK(t.lambda > 0);
    CHECK(t.alpha < 1e-20); // uniform shift keeps the initial slopes (up to rounding)
    CHECK(t.beta == Approx(22 * std::exp(2 * -0.2)).epsilon(1e-12));
    CHECK(f == Approx(t.total()).epsilon(1e-14));
    // Volume term by hand: the shift removes 0.002 m over every cell.
    Real vol = 0;
    for (std::size_t i = 0; i < V.size(); ++i) {
        const Real r = (0.002 * 0.01 * 0.05 - V[i]) / 1e-6; // cm^3
        vol += r * r;
    }
    CHECK(t.volume == Approx(vol).epsilon(1e-10));
}

TEST_CASE("signed tetrahedra agree with Cayley-Menger when positively oriented", "[optimise]") {
    std::mt19937 rng(9);
    std::uniform_real_distribution<Real> u(-1, 1);
    int positive = 0;
    for (int k = 0; k < 200; ++k) {
        Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng)),
            d(u(rng), u(rng), u(rng));
        const Real v = tetra_volume(a, b, c, d);
        const Real cm = tetra_volume_cayley_menger(a, b, c, d);
        if (v > 0) ++positive;
        CHECK(std::abs(v) == Approx(cm).epsilon(1e-9).margin(1e-12));
        // Swapping two vertices flips the sign (what the Cayley-Menger root cannot see).
        CHECK(tetra_volume(b, a, c, d) == Approx(-v).margin(1e-15));
    }
    CHECK(positive > 50);
    CHECK(positive < 150);
    // Unit corner tetrahedron: right-handed (e_x, e_y, e_z) gives +1/6.
    CHECK(tetra_volume(Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)) ==
          Approx(1.0 / 6));
}

TEST_CASE("cell volume: six tetrahedra equal dx dz/6 (d0 + 2 d1 + d2 + 2 d3), the diagonal 1-3",
          "[optimise]") {
    std::mt19937 rng(11);
    std::uniform_real_distribution<Real> u(-1, 1);
    for (int k = 0; k < 100; ++k) {
        const Real s0 = u(rng), z0 = u(rng), dx = 0.5 + std::abs(u(rng)),
                   dz = 0.5 + std::abs(u(rng));
        const Real S[4] = {s0, s0 + dx, s0 + dx, s0};
        const Real Z[4] = {z0, z0, z0 + dz, z0 + dz};
        std::array<Vec3, 4> o, n;
        Real d[4];
        for (int c = 0; c < 4; ++c) {
            const Real y = 2 + u(rng);
            d[c] = 0.5 * u(rng); // either sign: the signed sum stays exact
            o[c] = Vec3(S[c], y, Z[c]);
            n[c] = Vec3(S[c], y - d[c], Z[c]);
        }
        // corners 1 and 3 are in both triangles of the cell (liner::cell_triangles)
        const Real closed = dx * dz / 6 * (d[0] + 2 * d[1] + d[2] + 2 * d[3]);
        CHECK(cell_volume_3d(o, n) == Approx(closed).epsilon(1e-12).margin(1e-14));
    }
    // Uniform removal of depth 1 over a unit cell: volume 1, positive.
    std::array<Vec3, 4> o{Vec3(0, 1, 0), Vec3(1, 1, 0), Vec3(1, 1, 1), Vec3(0, 1, 1)};
    std::array<Vec3, 4> n{Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 1), Vec3(0, 0, 1)};
    CHECK(cell_volume_3d(o, n) == Approx(1.0));
}

TEST_CASE("bad inputs throw InputError naming the key", "[optimise]") {
    auto p = test::lethabo_wave(0.05);
    std::vector<Real> V(p.s.size() - 1, 1e-7), g(p.s.size());
    Weights w;
    auto bad = p;
    bad.s[3] = bad.s[2];
    CHECK_THROWS_AS(objective_2d(bad, V, w, p.y, g), InputError);
    bad = p;
    bad.length_L = 0;
    CHECK_THROWS_WITH(objective_2d(bad, V, w, p.y, g), Catch::Contains("length_L"));
    std::vector<Real> Vshort(3, 0.0);
    CHECK_THROWS_WITH(objective_2d(p, Vshort, w, p.y, g), Catch::Contains("V"));
    Weights wn;
    wn.lambda = -1;
    CHECK_THROWS_WITH(objective_2d(p, V, wn, p.y, g), Catch::Contains("lambda"));
    bad = p;
    bad.disc = Discretisation::radial;
    bad.pivot_h = p.y[4];
    CHECK_THROWS_WITH(objective_2d(bad, V, w, p.y, g), Catch::Contains("pivot_h"));
}
