#include "millwear/core/error.hpp"
#include "millwear/neighbor/spatial_sort.hpp"
#include "millwear/neighbor/verlet_list.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numeric>
#include <random>
#include <tuple>
#include <utility>

using namespace mw;
using neighbor::PairList;
using neighbor::VerletList;

namespace {

using Pair = std::pair<GlobalId, GlobalId>;

/// n particles in a box, the last n_ghost of them ghosts, ids a random permutation of 0..n-1.
ParticleStore random_store(std::size_t n, std::size_t n_ghost, Real box, Real r_lo, Real r_hi,
                           unsigned seed) {
    std::mt19937_64 g(seed);
    std::uniform_real_distribution<Real> u(0, 1);
    std::vector<GlobalId> ids(n);
    std::iota(ids.begin(), ids.end(), GlobalId{0});
    std::shuffle(ids.begin(), ids.end(), g);
    ParticleStore s;
    s.mass_per_r3 = {mass_per_r3_of(7800), mass_per_r3_of(2500)};
    for (std::size_t i = 0; i < n; ++i) {
        const Real r = r_lo + (r_hi - r_lo) * u(g);
        const Vec3 x(box * u(g), box * u(g), 2 * box * u(g));
        const std::size_t k = push_particle(s, ids[i], static_cast<TypeId>(i % 2), r, x,
                                            Vec3(u(g), u(g), u(g)), Vec3(u(g), 0, 0));
        s.force[k] = Vec3(static_cast<Real>(ids[i]), 0, 0);
        s.e_impact[k] = static_cast<Real>(ids[i]) * 0.5;
    }
    s.n_owned = n - n_ghost;
    return s;
}

/// The pair rule by brute force: every pair within r_a + r_b + skin whose smaller-id particle is
/// owned, as (smaller id, larger id).
std::vector<Pair> brute_force(const ParticleStore& s, Real skin) {
    std::vector<Pair> out;
    for (std::size_t i = 0; i < s.size(); ++i)
        for (std::size_t j = i + 1; j < s.size(); ++j) {
            const std::size_t lo = s.id[i] < s.id[j] ? i : j;
            if (lo >= s.n_owned) continue;
            const Real cut = s.radius[i] + s.radius[j] + skin;
            if ((s.position[i] - s.position[j]).squaredNorm() < cut * cut)
                out.emplace_back(std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j]));
        }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<Pair> listed(const ParticleStore& s, const PairList& pl, bool& rule) {
    std::vector<Pair> out;
    rule = pl.a.size() == pl.b.size();
    for (std::size_t k = 0; k < pl.size(); ++k) {
        const auto a = static_cast<std::size_t>(pl.a[k]), b = static_cast<std::size_t>(pl.b[k]);
        rule = rule && a < s.n_owned && b < s.size() && s.id[a] < s.id[b];
        out.emplace_back(s.id[a], s.id[b]);
    }
    std::sort(out.begin(), out.end());
    return out;
}

} // namespace

TEST_CASE("Verlet list equals the brute-force pair rule", "[neighbor][verlet]") {
    struct Case {
        std::size_t n, n_ghost;
        Real box, r_lo, r_hi, skin;
        unsigned seed;
    };
    const std::vector<Case> cases{
        {1500, 300, 0.3, 0.005, 0.02, 0.003, 1}, // mixed sizes, ghosts
        {1200, 0, 0.2, 0.01, 0.01, 0.0, 2},      // monodisperse, no skin, no ghosts
        {800, 400, 0.1, 0.002, 0.03, 0.01, 3},   // dense, half ghosts
        {50, 10, 0.05, 0.001, 0.004, 0.001, 4},  // sparse, a handful
    };
    for (const Case& c : cases) {
        CAPTURE(c.seed);
        ParticleStore s = random_store(c.n, c.n_ghost, c.box, c.r_lo, c.r_hi, c.seed);
        VerletList vl;
        PairList pl;
        vl.build(s, c.skin, pl);
        bool rule = false;
        const auto got = listed(s, pl, rule);
        CHECK(rule);
        CHECK(std::adjacent_find(got.begin(), got.end()) == got.end());
        const auto expect = brute_force(s, c.skin);
        CHECK(got.size() == expect.size());
        CHECK(got == expect);
        CHECK(!expect.empty());
        // the cell edge covers the largest interaction range
        const Real r_max = *std::max_element(s.radius.begin(), s.radius.end());
        CHECK(vl.cells().cell_size() >= 2 * r_max + c.skin);
        CHECK_FALSE(vl.exceeded_half_skin(s));
        // the bins freed between builds (4 B a particle at least); the next build makes them
        // again and lists the same pairs in the same order
        const std::size_t held = vl.memory_bytes();
        vl.release_cells();
        CHECK(held - vl.memory_bytes() >= 4 * s.size());
        CHECK(vl.cells().entries().empty());
        PairList again;
        vl.build(s, c.skin, again);
        CHECK(vl.memory_bytes() == held);
        CHECK(std::equal(again.a.begin(), again.a.end(), pl.a.begin(), pl.a.end()));
        CHECK(std::equal(again.b.begin(), again.b.end(), pl.b.begin(), pl.b.end()));
    }
}

TEST_CASE("Verlet list with a far-away ball and with touching balls", "[neighbor][verlet]") {
    ParticleStore s = random_store(600, 100, 0.1, 0.004, 0.008, 7);
    // one ball far away would need ~1e12 cells of 2 r_max + skin: the grid coarsens instead
    s.position[3] = Vec3(1e4, -2e4, 5e3);
    // two balls exactly touching (distance = r_a + r_b) are listed with skin 0 only if closer
    s.position[10] = Vec3(0.5, 0.5, 0.5);
    s.position[11] = Vec3(0.5 + s.radius[10] + s.radius[11], 0.5, 0.5);
    VerletList vl;
    PairList pl;
    vl.build(s, 0.0, pl);
    bool rule = false;
    CHECK(listed(s, pl, rule) == brute_force(s, 0.0));
    CHECK(rule);
    CHECK(vl.cells().n_cells() <= 8 * s.size());
    vl.build(s, 1e-6, pl);
    CHECK(listed(s, pl, rule) == brute_force(s, 1e-6));

    ParticleStore bad = s;
    bad.position[0] = Vec3(std::nan(""), 0, 0);
    CHECK_THROWS_AS(vl.build(bad, 0.0, pl), RunFailure);
    CHECK_THROWS_AS(vl.build(s, -1.0, pl), std::invalid_argument);

    ParticleStore empty;
    vl.build(empty, 0.1, pl);
    CHECK(pl.size() == 0);
    CHECK_FALSE(vl.exceeded_half_skin(empty));
}

TEST_CASE("exceeded_half_skin triggers exactly past skin/2", "[neighbor][verlet]") {
    ParticleStore s;
    s.mass_per_r3 = {mass_per_r3_of(7800)};
    // exactly representable numbers, so the displacement is exact
    for (int i = 0; i < 4; ++i)
        push_particle(s, i, 0, 0.125, Vec3(i, 0.25, 0.5), Vec3::Zero(), Vec3::Zero());
    s.n_owned = 3; // the fourth is a ghost: its motion never triggers a rebuild
    VerletList vl;
    PairList pl;
    const Real skin = 0.5;
    vl.build(s, skin, pl);
    CHECK_FALSE(vl.exceeded_half_skin(s));
    s.position[3] = Vec3(100, 100, 100);
    CHECK_FALSE(vl.exceeded_half_skin(s));
    s.position[1] = Vec3(1, 0.25 + 0.25, 0.5); // moved exactly skin/2
    CHECK_FALSE(vl.exceeded_half_skin(s));
    s.position[1] = Vec3(1, std::nextafter(0.5, 1.0), 0.5); // just past
    CHECK(vl.exceeded_half_skin(s));
    s.position[1] = Vec3(1, 0.25, 0.5);
    s.position[2] = Vec3(2 + 0.15, 0.25 + 0.2, 0.5); // |d| = 0.25 along a diagonal
    CHECK_FALSE(vl.exceeded_half_skin(s));
    s.position[2] = Vec3(2 + 0.15, 0.25 + 0.2001, 0.5);
    CHECK(vl.exceeded_half_skin(s));
    s.position[2] = Vec3(2, 0.25, 0.5);
    s.n_owned = 2; // the owned set changed: rebuild
    CHECK(vl.exceeded_half_skin(s));
}

TEST_CASE("spatial sort: every key form gives the order of (z, y, x cell, id)",
          "[neighbor][sort]") {
    // one 64-bit key (small ids and cells), the cells' code beside the id (ids near 2^60), three
    // cells and the id (a particle a million metres away and ids near 2^60), and one key with a
    // large cell range (the far particle, small ids): each against a plain sort of the tuples
    const Real h = 0.025;
    for (int form = 0; form < 4; ++form) {
        ParticleStore s = random_store(2000, 0, 0.3, 0.005, 0.01, 11 + form);
        std::mt19937_64 rng(3 + static_cast<unsigned>(form));
        std::vector<std::size_t> order(s.n_owned);
        std::iota(order.begin(), order.end(), std::size_t{0});
        std::shuffle(order.begin(), order.end(), rng);
        for (std::size_t i = 0; i < s.n_owned; ++i) // ids unique, not in store order
            s.id[i] = static_cast<GlobalId>(order[i]) +
                      (form == 1 || form == 2 ? (GlobalId{1} << 60) : 0);
        if (form >= 2) s.position[7] = Vec3(0.1, 0.2, 1.0e6);
        Real lo[3];
        for (int c = 0; c < 3; ++c) lo[c] = s.position[0][c];
        for (std::size_t i = 0; i < s.n_owned; ++i)
            for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], s.position[i][c]);
        const auto cell = [&](std::size_t i, int c) {
            return static_cast<std::int64_t>(std::floor((s.position[i][c] - lo[c]) / h));
        };
        std::vector<std::size_t> ref(s.n_owned);
        std::iota(ref.begin(), ref.end(), std::size_t{0});
        std::sort(ref.begin(), ref.end(), [&](std::size_t a, std::size_t b) {
            return std::tuple{cell(a, 2), cell(a, 1), cell(a, 0), s.id[a]} <
                   std::tuple{cell(b, 2), cell(b, 1), cell(b, 0), s.id[b]};
        });
        CHECK(neighbor::spatial_sort(s, h) == ref);
    }
}

TEST_CASE("spatial sort is a permutation that keeps all fields together", "[neighbor][sort]") {
    ParticleStore s = random_store(3000, 200, 0.3, 0.005, 0.01, 9);
    const Real h = 0.025;
    const auto perm = neighbor::spatial_sort(s, h);
    REQUIRE(perm.size() == s.n_owned);
    std::vector<std::size_t> sorted = perm;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::size_t> iota(s.n_owned);
    std::iota(iota.begin(), iota.end(), std::size_t{0});
    CHECK(sorted == iota);

    const ParticleStore before = s;
    neighbor::apply_permutation(s, perm);
    std::size_t bad = 0;
    for (std::size_t k = 0; k < s.n_owned; ++k) {
        const std::size_t o = perm[k];
        if (s.id[k] != before.id[o] || s.material[k] != before.material[o] ||
            s.radius[k] != before.radius[o] || s.position[k] != before.position[o] ||
            s.velocity[k] != before.velocity[o] || s.omega[k] != before.omega[o] ||
            s.force[k] != before.force[o] || s.torque[k] != before.torque[o] ||
            s.e_impact[k] != before.e_impact[o] || s.e_abrasion[k] != before.e_abrasion[o])
            ++bad;
    }
    CHECK(bad == 0);
    for (std::size_t g = s.n_owned; g < s.size(); ++g) // ghosts untouched
        if (s.id[g] != before.id[g] || s.position[g] != before.position[g]) ++bad;
    CHECK(bad == 0);

    // cells in z-major order: the z cell never decreases, then y within a z layer
    Real zmin = 1e9, ymin = 1e9;
    for (std::size_t i = 0; i < s.n_owned; ++i) {
        zmin = std::min(zmin, s.position[i].z());
        ymin = std::min(ymin, s.position[i].y());
    }
    bool ordered = true;
    for (std::size_t k = 1; k < s.n_owned; ++k) {
        const auto cz0 = std::floor((s.position[k - 1].z() - zmin) / h);
        const auto cz1 = std::floor((s.position[k].z() - zmin) / h);
        ordered = ordered && cz1 >= cz0;
    }
    CHECK(ordered);

    // the order depends on the particles, not on how they were stored: sorting again is the
    // identity, and a shuffled copy sorts to the same id sequence
    const auto again = neighbor::spatial_sort(s, h);
    CHECK(again == iota);
    ParticleStore shuffled = before;
    std::vector<std::size_t> sh = iota;
    std::shuffle(sh.begin(), sh.end(), std::mt19937_64(5));
    neighbor::apply_permutation(shuffled, sh);
    neighbor::apply_permutation(shuffled, neighbor::spatial_sort(shuffled, h));
    CHECK(std::equal(shuffled.id.begin(), shuffled.id.begin() + static_cast<long>(s.n_owned),
                     s.id.begin()));

    // pair lists are the same set after sorting
    VerletList vl;
    PairList pl;
    bool rule = false;
    vl.build(before, 0.002, pl);
    const auto p0 = listed(before, pl, rule);
    vl.build(s, 0.002, pl);
    CHECK(listed(s, pl, rule) == p0);

    std::vector<std::size_t> not_perm = iota;
    not_perm[0] = not_perm[1];
    CHECK_THROWS_AS(neighbor::apply_permutation(s, not_perm), std::invalid_argument);
    not_perm.pop_back();
    CHECK_THROWS_AS(neighbor::apply_permutation(s, not_perm), std::invalid_argument);
    CHECK_THROWS_AS(neighbor::spatial_sort(s, 0.0), std::invalid_argument);
}

TEST_CASE("the 32-bit sort in lent storage is the same permutation; forces may be skipped",
          "[neighbor][sort]") {
    ParticleStore s = random_store(3000, 200, 0.3, 0.005, 0.01, 10);
    const Real h = 0.025;
    const auto ref = neighbor::spatial_sort(s, h);
    // a rebuild lends its force and torque arrays: keys in one, permutation and marks in the other
    std::vector<Real> lend_keys(3 * s.n_owned), lend_perm(3 * s.n_owned);
    Scratch keys(scratch_bytes(std::span<Real>(lend_keys)));
    Scratch marks(scratch_bytes(std::span<Real>(lend_perm)));
    const auto perm = marks.take<std::uint32_t>(s.n_owned);
    neighbor::spatial_sort(s, h, perm, keys);
    CHECK(keys.placed() == 1);
    CHECK(std::equal(perm.begin(), perm.end(), ref.begin(), ref.end()));

    const ParticleStore before = s;
    neighbor::apply_permutation(s, std::span<const std::uint32_t>(perm), marks, true);
    CHECK(marks.placed() == 2);
    std::size_t bad = 0, forces_moved = 0;
    for (std::size_t k = 0; k < s.n_owned; ++k) {
        const std::size_t o = ref[k];
        if (s.id[k] != before.id[o] || s.radius[k] != before.radius[o] ||
            s.position[k] != before.position[o] || s.velocity[k] != before.velocity[o] ||
            s.omega[k] != before.omega[o] || s.e_impact[k] != before.e_impact[o])
            ++bad;
        if (s.force[k] != before.force[k] || s.torque[k] != before.torque[k]) ++forces_moved;
    }
    CHECK(bad == 0);
    CHECK(forces_moved == 0); // skipped: left as they were
    // without the skip they move with the rest, as the 64-bit overload moves them
    ParticleStore all = before, all64 = before;
    Scratch none;
    neighbor::apply_permutation(all, std::span<const std::uint32_t>(perm), none, false);
    neighbor::apply_permutation(all64, ref);
    for (std::size_t k = 0; k < all.n_owned; ++k)
        if (all.force[k] != all64.force[k] || all.torque[k] != all64.torque[k] ||
            all.id[k] != all64.id[k])
            ++bad;
    CHECK(bad == 0);

    std::vector<std::uint32_t> short_perm(s.n_owned - 1);
    CHECK_THROWS_AS(neighbor::spatial_sort(s, h, std::span<std::uint32_t>(short_perm), none),
                    std::invalid_argument);
    std::vector<std::uint32_t> not_perm(perm.begin(), perm.end());
    not_perm[0] = not_perm[1];
    CHECK_THROWS_AS(
        neighbor::apply_permutation(s, std::span<const std::uint32_t>(not_perm), none, true),
        std::invalid_argument);
}

TEST_CASE("Verlet build of 20,000 balls is O(N) and fast", "[neighbor][speed]") {
    // A settled-charge density: 20,000 balls of 10-20 mm radius at ~55 % solids.
    const std::size_t n = 20000;
    const Real r_lo = 0.01, r_hi = 0.02;
    const Real mean_vol = 4.0 / 3 * pi * 0.5 * (r_lo * r_lo * r_lo + r_hi * r_hi * r_hi) * 0.6;
    const Real side = std::cbrt(n * mean_vol / 0.55 / 2);
    ParticleStore s = random_store(n, 2000, side, r_lo, r_hi, 12);
    neighbor::apply_permutation(s, neighbor::spatial_sort(s, 2 * r_hi + 0.002));
    VerletList vl;
    PairList pl;
    vl.build(s, 0.002, pl); // warm-up: buffers sized
    const int reps = 10;
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < reps; ++k) vl.build(s, 0.002, pl);
    const auto t1 = std::chrono::steady_clock::now();
    const double ms = std::chrono::duration<double, std::milli>(t1 - t0).count() / reps;
    std::cout << "neighbor: Verlet build of " << n << " balls (" << pl.size() << " pairs): " << ms
              << " ms\n";
    CHECK(pl.size() > n); // dense enough to be a real test
    CHECK(ms < 100.0);    // generous on a shared 2-core machine; O(N^2) would take ~1 s
}

TEST_CASE("pair list order: the half-stencil sweep, pair by pair (one test per candidate)",
          "[neighbor][verlet]") {
    // One large particle makes the cells large: rows of far more than 64 candidates, so the
    // chunked, branch-free distance tests cross chunk boundaries.
    for (const unsigned seed : {3u, 4u}) {
        ParticleStore s = random_store(4000, 600, 1.0, 0.01, 0.03, seed);
        s.radius[7] = 0.12;
        VerletList vl;
        PairList pl;
        const Real skin = 0.02;
        vl.build(s, skin, pl);
        CHECK(vl.half_skin_limit2() == 0.25 * skin * skin);
        // the reference: every candidate of the stencil in sweep order, one branch per test
        const auto& cells = vl.cells();
        const auto dims = cells.dims();
        const auto& ent = cells.entries();
        std::vector<LocalIndex> ra, rb;
        std::size_t longest_row = 0;
        auto test = [&](LocalIndex i, LocalIndex j) {
            const auto ii = static_cast<std::size_t>(i), jj = static_cast<std::size_t>(j);
            const Vec3 d = s.position[jj] - s.position[ii];
            const Real cut = s.radius[ii] + s.radius[jj] + skin;
            if (d.x() * d.x() + d.y() * d.y() + d.z() * d.z() < cut * cut) {
                const bool i_lo = s.id[ii] < s.id[jj];
                if ((i_lo ? ii : jj) < s.n_owned) {
                    ra.push_back(i_lo ? i : j);
                    rb.push_back(i_lo ? j : i);
                }
            }
        };
        for (std::int64_t cz = 0; cz < dims[2]; ++cz)
            for (std::int64_t cy = 0; cy < dims[1]; ++cy)
                for (std::int64_t cx = 0; cx < dims[0]; ++cx) {
                    const std::int64_t c = cells.linear(cx, cy, cz);
                    const std::int64_t x0 = std::max<std::int64_t>(cx - 1, 0);
                    const std::int64_t x1 = std::min(cx + 1, dims[0] - 1);
                    std::vector<std::pair<std::size_t, std::size_t>> rows;
                    if (cy + 1 < dims[1])
                        rows.emplace_back(cells.begin(cells.linear(x0, cy + 1, cz)),
                                          cells.begin(cells.linear(x1, cy + 1, cz) + 1));
                    if (cz + 1 < dims[2])
                        for (std::int64_t iy = std::max<std::int64_t>(cy - 1, 0);
                             iy <= std::min(cy + 1, dims[1] - 1); ++iy)
                            rows.emplace_back(cells.begin(cells.linear(x0, iy, cz + 1)),
                                              cells.begin(cells.linear(x1, iy, cz + 1) + 1));
                    const std::size_t own_end = cells.begin(cells.linear(x1, cy, cz) + 1);
                    for (std::size_t e = cells.begin(c); e < cells.begin(c + 1); ++e) {
                        for (std::size_t f = e + 1; f < own_end; ++f) test(ent[e], ent[f]);
                        for (const auto& [f0, f1] : rows) {
                            longest_row = std::max(longest_row, f1 - f0);
                            for (std::size_t f = f0; f < f1; ++f) test(ent[e], ent[f]);
                        }
                    }
                }
        CHECK(longest_row > 64);
        REQUIRE(ra.size() > 1000);
        CHECK(std::equal(pl.a.begin(), pl.a.end(), ra.begin(), ra.end()));
        CHECK(std::equal(pl.b.begin(), pl.b.end(), rb.begin(), rb.end()));
    }
}
