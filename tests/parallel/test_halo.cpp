#include "millwear/neighbor/spatial_sort.hpp"
#include "millwear/neighbor/verlet_list.hpp"
#include "millwear/parallel/slab_decomposition.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "support.hpp"
#include <algorithm>
#include <utility>

using namespace mw;
using parallel::Comm;
using parallel::SlabDecomposition;

namespace {

using Pair = std::pair<GlobalId, GlobalId>;

/// All pairs of the reference set with |x_a - x_b| < r_a + r_b + skin, (min id, max id), sorted.
std::vector<Pair> brute_force(const ParticleStore& s, Real skin) {
    std::vector<Pair> out;
    for (std::size_t i = 0; i < s.size(); ++i)
        for (std::size_t j = i + 1; j < s.size(); ++j) {
            const Real cut = s.radius[i] + s.radius[j] + skin;
            if ((s.position[i] - s.position[j]).squaredNorm() < cut * cut)
                out.emplace_back(std::min(s.id[i], s.id[j]), std::max(s.id[i], s.id[j]));
        }
    std::sort(out.begin(), out.end());
    return out;
}

/// A toy pair force, a function of the pair only: f_ab = (r_a + r_b + skin - d) * (x_a - x_b).
Vec3 toy_force(const ParticleStore& s, std::size_t a, std::size_t b, Real skin) {
    const Vec3 d = s.position[a] - s.position[b];
    return (s.radius[a] + s.radius[b] + skin - d.norm()) * d;
}

struct Config {
    unsigned seed;
    test::Box box;
    Real skin;
};

} // namespace

TEST_CASE("halo + Verlet lists compute every pair exactly once on one rank", "[parallel][halo]") {
    const Comm comm(MPI_COMM_WORLD);
    std::vector<Config> configs;
    {
        Config c{3, {}, 0.004};
        c.box.spill = 0.02; // some balls stick out of the end walls' planes
        configs.push_back(c);
        Config d{5, {}, 0.01};
        d.box.z_hi = 0.4; // slabs 0.1 thick on 4 ranks, cutoff 0.13: ghosts from two slabs away
        d.box.r_lo = 0.02;
        d.box.r_hi = 0.06;
        configs.push_back(d);
        Config e{8, {}, 0.002};
        e.box.x_hi = e.box.y_hi = 0.05; // dense column: many pairs across every boundary
        configs.push_back(e);
    }
    for (const Config& cfg : configs) {
        CAPTURE(cfg.seed);
        const std::size_t n = 700;
        ParticleStore ref = test::reference(n, cfg.box, cfg.seed);
        ParticleStore s = test::round_robin(n, cfg.box, cfg.seed, comm);
        SlabDecomposition dec(MPI_COMM_WORLD, cfg.box.z_lo, cfg.box.z_hi);
        HistoryList hist;
        dec.migrate(s, hist);
        const Real cutoff = 2 * cfg.box.r_hi + cfg.skin;
        const parallel::HaloPlan plan = dec.build_halo(s, cutoff);
        CHECK(plan.n_ghost() == s.n_ghost()); // local: CHECK, so no rank leaves the collectives
        REQUIRE(comm.sum(static_cast<std::int64_t>(plan.n_sent())) ==
                comm.sum(static_cast<std::int64_t>(plan.n_ghost())));
        CHECK(plan.bytes_per_forward() == plan.n_sent() * 9 * sizeof(Real));
        if (comm.size() == 1) CHECK(plan.n_ghost() == 0);

        // ghosts carry the owner's fields; their reverse_sum fields start at zero
        std::size_t bad = 0;
        for (std::size_t g = s.n_owned; g < s.size(); ++g) {
            const auto i = static_cast<std::size_t>(s.id[g]);
            if (!test::same_fields(s, g, ref, i, [](Sync y) { return y != Sync::reverse_sum; }))
                ++bad;
            if (s.force[g] != Vec3::Zero() || s.e_impact[g] != 0) ++bad;
        }
        CHECK(bad == 0);

        neighbor::VerletList vl;
        neighbor::PairList pl;
        vl.build(s, cfg.skin, pl);
        std::vector<Pair> mine;
        bool rule = true;
        for (std::size_t k = 0; k < pl.size(); ++k) {
            const auto a = static_cast<std::size_t>(pl.a[k]), b = static_cast<std::size_t>(pl.b[k]);
            rule = rule && a < s.n_owned && s.id[a] < s.id[b];
            mine.emplace_back(s.id[a], s.id[b]);
        }
        CHECK(rule);
        auto all = test::gather(comm, mine);
        if (comm.rank() == 0) {
            std::sort(all.begin(), all.end());
            CHECK(std::adjacent_find(all.begin(), all.end()) == all.end()); // each pair once
            const auto expect = brute_force(ref, cfg.skin);
            CHECK(all.size() == expect.size());
            CHECK(all == expect);
            CHECK(expect.size() > 100);
        }

        // A pair force through the pair list + reverse sum equals the brute-force sum per ball.
        s.force.matrix().setZero();
        for (std::size_t k = 0; k < pl.size(); ++k) {
            const auto a = static_cast<std::size_t>(pl.a[k]), b = static_cast<std::size_t>(pl.b[k]);
            const Vec3 f = toy_force(s, a, b, cfg.skin);
            s.force[a] += f;
            s.force[b] -= f;
        }
        plan.reverse(s);
        std::vector<Vec3> f_ref(n, Vec3::Zero());
        for (const auto& [ia, ib] : brute_force(ref, cfg.skin)) {
            const Vec3 f = toy_force(ref, static_cast<std::size_t>(ia),
                                     static_cast<std::size_t>(ib), cfg.skin);
            f_ref[static_cast<std::size_t>(ia)] += f;
            f_ref[static_cast<std::size_t>(ib)] -= f;
        }
        std::size_t bad_f = 0;
        for (std::size_t i = 0; i < s.n_owned; ++i)
            if ((s.force[i] - f_ref[static_cast<std::size_t>(s.id[i])]).norm() > 1e-14) ++bad_f;
        for (std::size_t g = s.n_owned; g < s.size(); ++g)
            if (s.force[g] != Vec3::Zero()) ++bad_f;
        CHECK(bad_f == 0);
    }
}

TEST_CASE("halo forward and reverse move the right fields", "[parallel][halo]") {
    const Comm comm(MPI_COMM_WORLD);
    test::Box box;
    box.x_hi = box.y_hi = 0.05;
    const std::size_t n = 500;
    ParticleStore s = test::round_robin(n, box, 21, comm);
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    HistoryList hist;
    dec.migrate(s, hist);
    const parallel::HaloPlan plan = dec.build_halo(s, 0.05);

    // Copies per id over all ranks (how many ghosts of each particle exist).
    std::vector<std::int64_t> copies(n, 0);
    for (std::size_t g = s.n_owned; g < s.size(); ++g) ++copies[static_cast<std::size_t>(s.id[g])];
    comm.sum_in_place(copies);
    if (comm.size() > 1) {
        CHECK(comm.sum(static_cast<std::int64_t>(plan.n_ghost())) > 0);
    }

    // forward(store): every_step fields change on the owner and reach the ghosts; others do not.
    for (std::size_t i = 0; i < s.n_owned; ++i) {
        const auto id = static_cast<Real>(s.id[i]);
        s.position[i] = Vec3(id, 2 * id, 3 * id);
        s.velocity[i] = Vec3(-id, 0.5, 1);
        s.omega[i] = Vec3(0, id, 0);
        s.radius[i] = -1; // on_ghost_create: must not travel in forward()
        s.force[i] = Vec3(9, 9, 9);
    }
    plan.forward(s);
    std::size_t bad = 0;
    for (std::size_t g = s.n_owned; g < s.size(); ++g) {
        const auto id = static_cast<Real>(s.id[g]);
        if (s.position[g] != Vec3(id, 2 * id, 3 * id) || s.velocity[g] != Vec3(-id, 0.5, 1) ||
            s.omega[g] != Vec3(0, id, 0) || s.radius[g] < 0 || s.force[g] != Vec3::Zero())
            ++bad;
    }
    CHECK(bad == 0);

    // forward of an arbitrary per-particle field
    std::vector<int> tag(s.size(), -7);
    for (std::size_t i = 0; i < s.n_owned; ++i) tag[i] = static_cast<int>(s.id[i]) * 3 + 1;
    plan.forward(tag);
    std::size_t bad_tag = 0;
    for (std::size_t g = s.n_owned; g < s.size(); ++g)
        if (tag[g] != static_cast<int>(s.id[g]) * 3 + 1) ++bad_tag;
    CHECK(bad_tag == 0);
    std::vector<int> wrong(s.size() + 1);
    CHECK_THROWS_AS(plan.forward(wrong), std::logic_error);

    // reverse(store): owners gain every ghost's contribution, ghosts are zeroed after.
    for (std::size_t i = 0; i < s.size(); ++i) {
        const auto id = static_cast<Real>(s.id[i] + 1);
        s.force[i] = Vec3(id, 2 * id, 3 * id);
        s.torque[i] = Vec3(1, 1, 1);
        s.e_impact[i] = 1;
        s.e_abrasion[i] = 0.5;
        s.velocity[i] = Vec3(5, 5, 5); // every_step, not reverse_sum: untouched by reverse()
    }
    plan.reverse(s);
    std::size_t bad_r = 0;
    for (std::size_t i = 0; i < s.n_owned; ++i) {
        const auto c = static_cast<Real>(copies[static_cast<std::size_t>(s.id[i])]);
        const auto id = static_cast<Real>(s.id[i] + 1);
        if (s.force[i] != (1 + c) * Vec3(id, 2 * id, 3 * id) ||
            s.torque[i] != Vec3(1 + c, 1 + c, 1 + c) || s.e_impact[i] != 1 + c ||
            s.e_abrasion[i] != 0.5 * (1 + c) || s.velocity[i] != Vec3(5, 5, 5))
            ++bad_r;
    }
    for (std::size_t g = s.n_owned; g < s.size(); ++g)
        if (s.force[g] != Vec3::Zero() || s.torque[g] != Vec3::Zero() || s.e_impact[g] != 0 ||
            s.e_abrasion[g] != 0 || s.velocity[g] != Vec3(5, 5, 5))
            ++bad_r;
    CHECK(bad_r == 0);

    // reverse_add of a plain vector leaves the ghost entries as they are
    std::vector<Real> count(s.size(), 1.0);
    plan.reverse_add(count);
    std::size_t bad_c = 0;
    for (std::size_t i = 0; i < s.n_owned; ++i)
        if (count[i] != 1.0 + static_cast<Real>(copies[static_cast<std::size_t>(s.id[i])])) ++bad_c;
    for (std::size_t g = s.n_owned; g < s.size(); ++g)
        if (count[g] != 1.0) ++bad_c;
    CHECK(bad_c == 0);

    // rebuilding drops the old ghosts first (all balls now sit far above z_max: they belong to
    // the last rank, and only ranks within the cutoff of them keep ghosts)
    const parallel::HaloPlan again = dec.build_halo(s, 0.05);
    CHECK(s.size() == s.n_owned + again.n_ghost());
    // expected ghosts here: every particle owned elsewhere within the cutoff of this slab (the
    // first and last slabs reach to -inf / +inf)
    std::vector<Real> z_owned(s.n_owned);
    std::vector<int> rank_owned(s.n_owned, comm.rank());
    for (std::size_t i = 0; i < s.n_owned; ++i) z_owned[i] = s.position[i].z();
    const auto z_all = test::gather(comm, z_owned);
    const auto r_all = test::gather(comm, rank_owned);
    std::int64_t expect = 0;
    if (comm.rank() == 0) {
        const auto p = comm.size();
        for (int r = 0; r < p; ++r) {
            const Real lo = r == 0 ? -1e300 : dec.bounds()[static_cast<std::size_t>(r)];
            const Real hi = r == p - 1 ? 1e300 : dec.bounds()[static_cast<std::size_t>(r) + 1];
            std::int64_t c = 0;
            for (std::size_t k = 0; k < z_all.size(); ++k)
                if (r_all[k] != r && z_all[k] >= lo - 0.05 && z_all[k] < hi + 0.05) ++c;
            if (r == 0)
                expect = c;
            else
                MPI_Send(&c, 1, MPI_INT64_T, r, 7, comm.get());
        }
    } else {
        MPI_Recv(&expect, 1, MPI_INT64_T, 0, 7, comm.get(), MPI_STATUS_IGNORE);
    }
    CHECK(static_cast<std::int64_t>(s.n_ghost()) == expect);
    CHECK_THROWS_AS(dec.build_halo(s, -1.0), InputError);
}

TEST_CASE("owned and ghost order do not depend on the initial distribution", "[parallel][halo]") {
    const Comm comm(MPI_COMM_WORLD);
    test::Box box;
    box.x_hi = box.y_hi = 0.08;
    const std::size_t n = 600;
    const unsigned seed = 31;
    // two different starting distributions of the same particles, in different local orders
    ParticleStore s1 = test::round_robin(n, box, seed, comm);
    ParticleStore s2;
    for (std::size_t k = n; k-- > 0;)
        if (static_cast<int>((k / 7) % static_cast<std::size_t>(comm.size())) == comm.rank())
            test::push_random(s2, static_cast<GlobalId>(k), box, seed);
    s2.n_owned = s2.size();
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    HistoryList h1, h2;
    dec.migrate(s1, h1);
    dec.migrate(s2, h2);
    neighbor::apply_permutation(s1, neighbor::spatial_sort(s1, 0.05));
    neighbor::apply_permutation(s2, neighbor::spatial_sort(s2, 0.05));
    CHECK(s1.id == s2.id);
    const auto p1 = dec.build_halo(s1, 0.045);
    const auto p2 = dec.build_halo(s2, 0.045);
    CHECK(s1.id == s2.id); // ghosts too
    CHECK(s1.position.storage() == s2.position.storage());
    neighbor::VerletList v1, v2;
    neighbor::PairList l1, l2;
    v1.build(s1, 0.005, l1);
    v2.build(s2, 0.005, l2);
    CHECK(l1.a == l2.a);
    CHECK(l1.b == l2.b);
    CHECK(p1.bytes_per_forward() == p2.bytes_per_forward());
}

TEST_CASE("moving balls: skin rebuilds never miss a contact on any rank count",
          "[parallel][halo]") {
    const Comm comm(MPI_COMM_WORLD);
    test::Box box;
    box.x_hi = box.y_hi = 0.08;
    box.r_lo = 0.008;
    box.r_hi = 0.016;
    box.v_max = 0.6;
    const std::size_t n = 700;
    const unsigned seed = 41;
    const Real skin = 0.004, dt = 1e-3;
    ParticleStore ref = test::reference(n, box, seed);
    ParticleStore s = test::round_robin(n, box, seed, comm);
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    HistoryList hist;
    const auto move = [&](ParticleStore& p, std::size_t i) {
        auto x = p.position[i];
        auto v = p.velocity[i];
        x += dt * v;
        for (int c = 0; c < 3; ++c) {
            const Real hi = c == 2 ? 1.0 : 0.08;
            if (x[c] < 0 || x[c] > hi) v[c] = -v[c]; // turn back, never leave the box for long
        }
    };
    neighbor::VerletList vl;
    neighbor::PairList pl;
    parallel::HaloPlan plan;
    int rebuilds = 0;
    std::size_t missing = 0, extra = 0, contacts = 0;
    for (int step = 0; step < 120; ++step) {
        if (step == 0 || comm.max(vl.exceeded_half_skin(s) ? 1 : 0) == 1) {
            resize(s, s.n_owned);
            dec.migrate(s, hist);
            neighbor::apply_permutation(s, neighbor::spatial_sort(s, 2 * box.r_hi + skin));
            plan = dec.build_halo(s, 2 * box.r_hi + skin);
            vl.build(s, skin, pl);
            ++rebuilds;
        } else {
            plan.forward(s);
        }
        // contacts (overlap > 0) from the list
        std::vector<std::pair<GlobalId, GlobalId>> mine;
        for (std::size_t k = 0; k < pl.size(); ++k) {
            const auto a = static_cast<std::size_t>(pl.a[k]), b = static_cast<std::size_t>(pl.b[k]);
            if ((s.position[a] - s.position[b]).norm() < s.radius[a] + s.radius[b])
                mine.emplace_back(s.id[a], s.id[b]);
        }
        auto all = test::gather(comm, mine);
        if (comm.rank() == 0) {
            std::vector<std::pair<GlobalId, GlobalId>> expect;
            for (std::size_t i = 0; i < n; ++i)
                for (std::size_t j = i + 1; j < n; ++j)
                    if ((ref.position[i] - ref.position[j]).norm() < ref.radius[i] + ref.radius[j])
                        expect.emplace_back(ref.id[i], ref.id[j]);
            std::sort(all.begin(), all.end());
            std::vector<std::pair<GlobalId, GlobalId>> diff;
            std::set_difference(expect.begin(), expect.end(), all.begin(), all.end(),
                                std::back_inserter(diff));
            missing += diff.size();
            diff.clear();
            std::set_difference(all.begin(), all.end(), expect.begin(), expect.end(),
                                std::back_inserter(diff));
            extra += diff.size();
            contacts += expect.size();
        }
        for (std::size_t i = 0; i < s.n_owned; ++i) move(s, i);
        for (std::size_t i = 0; i < n; ++i) move(ref, i);
    }
    if (comm.rank() == 0) {
        CHECK(missing == 0);
        CHECK(extra == 0);
        CHECK(contacts > 500); // the test sees real contacts
    }
    CHECK(rebuilds > 5);  // the skin was exceeded many times ...
    CHECK(rebuilds < 60); // ... but not every step
}
