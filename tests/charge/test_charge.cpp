// Charge generation: filling, no overlap (brute force over a cell grid), region, determinism
// (also across ranks), mixtures 10:1, input errors, 200,000 balls timing (printed).
#include "millwear/charge/charge.hpp"
#include "millwear/core/error.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <map>
#include <tuple>

using namespace mw;
using namespace mw::charge;

namespace {

/// Smallest surface gap |x_i - x_j| - r_i - r_j over all pairs closer than the largest diameter
/// (every other pair has a positive gap), with a plain cell grid of cell = largest diameter.
/// Also counts pairs examined, so the caller sees the check did work.
Real min_gap(const std::vector<Ball>& b, std::int64_t& pairs) {
    Real rmax = 0;
    for (const auto& x : b) rmax = std::max(rmax, x.radius);
    const Real h = 2 * rmax;
    std::map<std::tuple<long, long, long>, std::vector<std::size_t>> cells;
    auto idx = [&](Real v) { return static_cast<long>(std::floor(v / h)); };
    for (std::size_t i = 0; i < b.size(); ++i)
        cells[{idx(b[i].position.x()), idx(b[i].position.y()), idx(b[i].position.z())}].push_back(
            i);
    Real gap = 1e300;
    pairs = 0;
    for (std::size_t i = 0; i < b.size(); ++i) {
        const long ci = idx(b[i].position.x()), cj = idx(b[i].position.y()),
                   ck = idx(b[i].position.z());
        for (long a = ci - 1; a <= ci + 1; ++a)
            for (long c = cj - 1; c <= cj + 1; ++c)
                for (long e = ck - 1; e <= ck + 1; ++e) {
                    const auto it = cells.find({a, c, e});
                    if (it == cells.end()) continue;
                    for (std::size_t j : it->second) {
                        if (j <= i) continue;
                        ++pairs;
                        const Real g =
                            (b[i].position - b[j].position).norm() - b[i].radius - b[j].radius;
                        gap = std::min(gap, g);
                    }
                }
    }
    return gap;
}

/// Largest violation of the allowed region (<= 0 when every ball is inside).
Real outside(const std::vector<Ball>& b, const MillSpace& m) {
    Real worst = -1e300;
    for (const auto& x : b) {
        const Real rxy = std::hypot(x.position.x(), x.position.y());
        worst = std::max({worst, rxy - (m.clearance_radius - x.radius), x.radius - x.position.z(),
                          x.position.z() - (m.length - x.radius)});
    }
    return worst;
}

Real target_volume(const ChargeRequest& q, const MillSpace& m) {
    return q.filling * pi * m.radius * m.radius * m.length * (1 - q.porosity);
}

} // namespace

TEST_CASE("balls_for_filling matches the target volume", "[charge]") {
    const MillSpace mill{0.275, 0.023, 0.253};
    for (Real J : {0.1, 0.2, 0.35, 0.45}) {
        for (Real por : {0.3, 0.4}) {
            ChargeRequest q;
            q.filling = J;
            q.porosity = por;
            q.sizes = {{0.0067, 1.0}};
            const auto n = balls_for_filling(q, mill);
            REQUIRE(n.size() == 1);
            const Real v = static_cast<Real>(n[0]) * pi * std::pow(0.0067, 3) / 6;
            const Real t = target_volume(q, mill);
            // the rounding is to the nearest ball
            CHECK(std::abs(v - t) <= 0.5 * pi * std::pow(0.0067, 3) / 6 + 1e-15);
        }
    }
    ChargeRequest mix;
    mix.filling = 0.3;
    mix.sizes = {{0.04, 0.25}, {0.02, 0.25}, {0.004, 0.5}};
    const auto n = balls_for_filling(mix, MillSpace{0.5, 0.5, 0.45});
    // number fractions kept to within one ball
    const Real total = static_cast<Real>(n[0] + n[1] + n[2]);
    CHECK(std::abs(static_cast<Real>(n[0]) - 0.25 * total) <= 1.5);
    CHECK(std::abs(static_cast<Real>(n[2]) - 0.5 * total) <= 1.5);

    ChargeRequest by_count;
    by_count.count = 1001;
    by_count.sizes = {{0.01, 1.0 / 3}, {0.02, 1.0 / 3}, {0.03, 1.0 / 3}};
    const auto nc = balls_for_filling(by_count, MillSpace{0.275, 0.1, 0.253});
    CHECK(nc[0] + nc[1] + nc[2] == 1001);
    CHECK(std::max({nc[0], nc[1], nc[2]}) - std::min({nc[0], nc[1], nc[2]}) <= 1);
}

TEST_CASE("size fractions by mass or by number, summing to 1 within 0.01", "[charge]") {
    const MillSpace mill{0.5, 0.5, 0.45};
    // A plant's make-up: half the mass in 40 mm balls, half in 20 mm ones.
    ChargeRequest q;
    q.filling = 0.3;
    q.basis = FractionBasis::mass;
    q.sizes = {{0.04, 0.5}, {0.02, 0.5}};
    const auto n = balls_for_filling(q, mill);
    const Real v40 = pi * std::pow(0.04, 3) / 6, v20 = pi * std::pow(0.02, 3) / 6;
    const Real m40 = static_cast<Real>(n[0]) * v40, m20 = static_cast<Real>(n[1]) * v20;
    CHECK(m40 / (m40 + m20) == Approx(0.5).margin(v40 / (m40 + m20))); // within one ball
    CHECK(static_cast<Real>(n[1]) / static_cast<Real>(n[0]) == Approx(8).epsilon(0.01));
    CHECK(m40 + m20 == Approx(target_volume(q, mill)).margin(v40));
    const auto f = number_fractions(q, mill);
    CHECK(f[0] == Approx(1.0 / 9));
    CHECK(f[1] == Approx(8.0 / 9));
    // The same fractions by number: as many 40 mm balls as 20 mm ones.
    q.basis = FractionBasis::number;
    const auto k = balls_for_filling(q, mill);
    CHECK(std::abs(k[0] - k[1]) <= 1);
    // By count: 900 balls by mass are 100 + 800.
    ChargeRequest c;
    c.count = 900;
    c.basis = FractionBasis::mass;
    c.sizes = {{0.04, 0.5}, {0.02, 0.5}};
    CHECK(balls_for_filling(c, mill) == std::vector<std::int64_t>{100, 800});
    // Rounded percentages are accepted and scaled to 1; 0.3 + 0.3 is not.
    c.sizes = {{0.04, 0.33}, {0.03, 0.33}, {0.02, 0.33}};
    const auto r = number_fractions(c, mill);
    CHECK(r[0] + r[1] + r[2] == Approx(1.0));
    c.sizes = {{0.04, 0.3}, {0.02, 0.3}};
    try {
        (void)balls_for_filling(c, mill);
        FAIL("0.3 + 0.3 accepted");
    } catch (const InputError& e) {
        CHECK(e.key() == "charge.sizes");
        CHECK_THAT(e.why(), Catch::Contains("mass fractions must sum to 1 (within 0.01), got 0.6"));
    }
}

TEST_CASE("placed charges: filling within 2 %, no overlap, inside the mill", "[charge]") {
    struct Case {
        MillSpace mill;
        Real J, porosity;
        std::vector<SizeClass> sizes;
    };
    const std::vector<Case> cases{
        {{0.275, 0.023, 0.253}, 0.20, 0.4, {{0.0067, 1.0}}}, // Moys lab slice
        {{0.275, 0.023, 0.253}, 0.45, 0.4, {{0.0067, 1.0}}}, // high filling
        {{0.15, 0.10, 0.14}, 0.30, 0.35, {{0.01, 0.5}, {0.005, 0.5}}},
        {{0.15, 0.10, 0.14}, 0.25, 0.40, {{0.02, 0.3}, {0.01, 0.3}, {0.005, 0.4}}},
    };
    for (const auto& c : cases) {
        ChargeRequest q;
        q.filling = c.J;
        q.porosity = c.porosity;
        q.sizes = c.sizes;
        q.seed = 7;
        const auto balls = place(q, c.mill);
        const auto n = balls_for_filling(q, c.mill);
        std::int64_t total = 0;
        for (auto x : n) total += x;
        REQUIRE(static_cast<std::int64_t>(balls.size()) == total);
        const Real v = solid_volume(balls);
        const Real t = target_volume(q, c.mill);
        INFO("J " << c.J << " porosity " << c.porosity << " classes " << c.sizes.size() << " balls "
                  << balls.size() << " volume " << v << " target " << t);
        CHECK(std::abs(v - t) / t < 0.02);
        std::int64_t pairs = 0;
        CHECK(min_gap(balls, pairs) >= 0);
        CHECK(pairs > static_cast<std::int64_t>(balls.size())); // neighbours were examined
        CHECK(outside(balls, c.mill) <= 0);
        // classes by count
        std::vector<std::int64_t> per(c.sizes.size(), 0);
        for (const auto& b : balls) {
            ++per[static_cast<std::size_t>(b.size_class)];
            CHECK(b.radius == c.sizes[static_cast<std::size_t>(b.size_class)].diameter / 2);
        }
        CHECK(per == n);
        // bottom-up: the charge's centre of mass is in the lower half of the mill
        Real ymean = 0;
        for (const auto& b : balls) ymean += b.position.y();
        CHECK(ymean / static_cast<Real>(balls.size()) < 0);
    }
}

TEST_CASE("mixture 10:1 places without overlap", "[charge]") {
    const MillSpace mill{0.12, 0.08, 0.11};
    ChargeRequest q;
    q.filling = 0.3;
    // small listed first (placement goes by size); a third of the volume in the small balls
    q.sizes = {{0.002, 0.998}, {0.02, 0.002}};
    const auto t0 = std::chrono::steady_clock::now();
    const auto balls = place(q, mill);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(balls.size() > 40000);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) std::printf("charge::place: 10:1 mixture, %zu balls: %.3f s\n", balls.size(), s);
    std::int64_t pairs = 0;
    const Real gap = min_gap(balls, pairs);
    INFO(balls.size() << " balls, min gap " << gap);
    CHECK(gap >= 0);
    CHECK(outside(balls, mill) <= 0);
    CHECK(std::abs(solid_volume(balls) - target_volume(q, mill)) / target_volume(q, mill) < 0.02);
    // the big balls come first (ids in order of generation)
    CHECK(balls.front().size_class == 1);
    CHECK(balls.back().size_class == 0);
}

TEST_CASE("a one-ball slice (L = d) gets one layer", "[charge]") {
    const Real d = 0.0067;
    for (Real L : {d, 1.01 * d, 1.2 * d}) {
        const MillSpace mill{0.275, L, 0.253};
        ChargeRequest q;
        q.filling = 0.3;
        q.sizes = {{d, 1.0}};
        const auto balls = place(q, mill);
        INFO("L/d " << L / d << ": " << balls.size() << " balls");
        CHECK(std::abs(solid_volume(balls) - target_volume(q, mill)) / target_volume(q, mill) <
              0.02);
        std::int64_t pairs = 0;
        CHECK(min_gap(balls, pairs) >= 0);
        CHECK(outside(balls, mill) <= 0);
        if (L == d)
            for (const auto& b : balls) REQUIRE(b.position.z() == d / 2);
    }
}

TEST_CASE("placement is deterministic and the same on every rank", "[charge][mpi]") {
    const MillSpace mill{0.275, 0.023, 0.253};
    ChargeRequest q;
    q.filling = 0.25;
    q.sizes = {{0.0067, 0.7}, {0.01, 0.3}};
    q.seed = 42;
    const auto a = place(q, mill);
    const auto b = place(q, mill);
    REQUIRE(a.size() == b.size());
    bool same = true;
    for (std::size_t i = 0; i < a.size(); ++i)
        same = same && a[i].position == b[i].position && a[i].size_class == b[i].size_class;
    CHECK(same);
    q.seed = 43;
    const auto c = place(q, mill);
    REQUIRE(c.size() == a.size());
    CHECK(c[0].position != a[0].position); // the seed matters
    // a checksum of the exact bits is the same on every rank
    std::uint64_t h = 1469598103934665603ull;
    for (const auto& x : a)
        for (int k = 0; k < 3; ++k) {
            std::uint64_t bits = 0;
            const double v = x.position[k];
            std::memcpy(&bits, &v, sizeof bits);
            h = (h ^ bits) * 1099511628211ull;
        }
    std::uint64_t lo = 0, hi = 0;
    MPI_Allreduce(&h, &lo, 1, MPI_UINT64_T, MPI_MIN, MPI_COMM_WORLD);
    MPI_Allreduce(&h, &hi, 1, MPI_UINT64_T, MPI_MAX, MPI_COMM_WORLD);
    CHECK(lo == hi);
}

TEST_CASE("bad charge input names the key and the allowed range", "[charge]") {
    const MillSpace mill{0.275, 0.023, 0.253};
    auto key_of = [&](ChargeRequest q, MillSpace m) -> std::string {
        try {
            balls_for_filling(q, m);
        } catch (const InputError& e) {
            CHECK(e.file() == "charge");
            return e.key();
        }
        return "no error";
    };
    ChargeRequest ok;
    ok.filling = 0.2;
    ok.sizes = {{0.0067, 1.0}};
    CHECK(key_of(ok, mill) == "no error");
    ChargeRequest q = ok;
    q.filling = 1.2;
    CHECK(key_of(q, mill) == "charge.filling");
    q = ok;
    q.porosity = 1.0;
    CHECK(key_of(q, mill) == "charge.porosity");
    q = ok;
    q.sizes = {{0.0067, 0.5}, {0.01, 0.4}};
    CHECK(key_of(q, mill) == "charge.sizes");
    q = ok;
    q.sizes = {{-0.01, 1.0}};
    CHECK(key_of(q, mill) == "charge.sizes.0.diameter");
    q = ok;
    q.sizes = {{0.0067, 0.5}, {0.03, 0.5}}; // longer than the mill
    CHECK(key_of(q, mill) == "charge.sizes.1.diameter");
    q = ok;
    q.count = -3;
    CHECK(key_of(q, mill) == "charge.count");
    q = ok;
    q.sizes = {};
    CHECK(key_of(q, mill) == "charge.sizes");
    CHECK(key_of(ok, MillSpace{0.275, 0.023, 0.3}) == "lifters");
    CHECK(key_of(ok, MillSpace{0.275, 0.0, 0.25}) == "mill.length");
    // too many balls to fit
    q = ok;
    q.count = 200000;
    try {
        place(q, mill);
        FAIL("no exception");
    } catch (const InputError& e) {
        CHECK(e.key() == "charge.count");
        CHECK(std::string(e.what()).find("cannot fit") != std::string::npos);
    }
}

TEST_CASE("200,000 balls: timing", "[charge][timing]") {
    const MillSpace mill{0.275, 0.3, 0.253};
    ChargeRequest q;
    q.count = 200000;
    q.sizes = {{0.0067, 1.0}};
    const auto t0 = std::chrono::steady_clock::now();
    const auto balls = place(q, mill);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE(balls.size() == 200000);
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0)
        std::printf("charge::place: 200000 balls of 6.7 mm in a 0.55 x 0.3 m mill: %.3f s\n", s);
    CHECK(outside(balls, mill) <= 0);
}
