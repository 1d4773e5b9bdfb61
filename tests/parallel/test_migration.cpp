#include "millwear/parallel/slab_decomposition.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "support.hpp"
#include <algorithm>
#include <cstring>
#include <tuple>

using namespace mw;
using parallel::Comm;
using parallel::SlabDecomposition;

namespace {

/// Deterministic history of particle `id`: a ball-ball entry with id+1 and, for even ids, a wall
/// entry. The state is a function of (owner, partner).
HistoryList history_of(GlobalId id) {
    HistoryList h;
    const auto make = [id](GlobalId partner) {
        HistoryEntry e;
        e.owner = static_cast<HistoryId>(id);
        e.partner = static_cast<HistoryId>(partner);
        const Real t = static_cast<Real>(id) + 0.125 * static_cast<Real>(partner);
        e.state.spring[0] = t;
        e.state.spring[1] = -t;
        e.state.spring[2] = 0.5 * t;
        e.state.impact = 2 * t + static_cast<Real>(id * 7 + partner);
        return e;
    };
    h.push_back(make(id + 1));
    if (id % 2 == 0) h.push_back(make(wall_partner(static_cast<int>(id % 3))));
    return h;
}

bool same_entry(const HistoryEntry& a, const HistoryEntry& b) {
    return a.owner == b.owner && a.partner == b.partner &&
           std::memcmp(&a.state, &b.state, sizeof(ContactState)) == 0;
}

bool entry_less(const HistoryEntry& a, const HistoryEntry& b) {
    return std::tie(a.owner, a.partner) < std::tie(b.owner, b.partner);
}

/// One explicit step with specular reflection at the end walls z = 0 and z = 1 (exact
/// arithmetic that the reference repeats bit for bit).
void advance(ParticleStore& s, std::size_t i, Real dt) {
    auto x = s.position[i];
    auto v = s.velocity[i];
    x += dt * v;
    for (int c = 0; c < 3; ++c) {
        const Real hi = c == 2 ? 1.0 : 0.2;
        if (x[c] < 0) {
            x[c] = -x[c];
            v[c] = -v[c];
        } else if (x[c] > hi) {
            x[c] = 2 * hi - x[c];
            v[c] = -v[c];
        }
    }
}

} // namespace

TEST_CASE("migrate preserves every particle, field and history entry", "[parallel][migrate]") {
    const Comm comm(MPI_COMM_WORLD);
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    test::Box box;
    box.v_max = 2.0; // with dt = 0.05 a particle crosses up to 0.1 per step
    const std::size_t n = 900;
    const unsigned seed = 11;
    ParticleStore s = test::round_robin(n, box, seed, comm);
    ParticleStore ref = test::reference(n, box, seed);
    // A few fast particles jump over whole slabs (0.25 thick on 4 ranks) in one step.
    for (std::size_t i = 0; i < s.n_owned; ++i)
        if (s.id[i] % 50 == 0)
            s.velocity[i] = Vec3(0.1, 0.0, 12.0 + 0.01 * static_cast<Real>(s.id[i]));
    for (std::size_t i = 0; i < n; ++i)
        if (ref.id[i] % 50 == 0)
            ref.velocity[i] = Vec3(0.1, 0.0, 12.0 + 0.01 * static_cast<Real>(ref.id[i]));

    HistoryList hist, ref_hist;
    for (std::size_t i = 0; i < s.n_owned; ++i)
        for (const auto& e : history_of(s.id[i])) hist.push_back(e);
    for (std::size_t i = 0; i < n; ++i)
        for (const auto& e : history_of(static_cast<GlobalId>(i))) ref_hist.push_back(e);
    const GlobalId id_sum = static_cast<GlobalId>(n * (n - 1) / 2);

    const Real dt = 0.05;
    std::int64_t moved = 0;
    for (int step = 1; step <= 60; ++step) {
        for (std::size_t i = 0; i < s.n_owned; ++i) advance(s, i, dt);
        for (std::size_t i = 0; i < n; ++i) advance(ref, i, dt);
        if (step % 3 != 0 && step != 1) continue;
        const auto st = dec.migrate(s, hist);
        moved += static_cast<std::int64_t>(st.left);
        REQUIRE(comm.sum(static_cast<std::int64_t>(st.left)) ==
                comm.sum(static_cast<std::int64_t>(st.arrived)));
        REQUIRE(parallel::global_count(comm, s.n_owned) == static_cast<std::int64_t>(n));
        REQUIRE(s.size() == s.n_owned);
        GlobalId local_sum = 0;
        bool in_slab = true;
        for (std::size_t i = 0; i < s.n_owned; ++i) {
            local_sum += s.id[i];
            in_slab = in_slab && dec.owner_of(s.position[i].z()) == comm.rank();
        }
        REQUIRE(comm.sum(local_sum) == id_sum);
        CHECK(comm.min(in_slab ? 1 : 0) == 1);
        // history lives with its owner
        std::vector<GlobalId> owned(s.id.begin(), s.id.end());
        std::sort(owned.begin(), owned.end());
        bool with_owner = true;
        for (const auto& h : hist)
            with_owner = with_owner && std::binary_search(owned.begin(), owned.end(), h.owner);
        CHECK(comm.min(with_owner ? 1 : 0) == 1);
        CHECK(std::is_sorted(hist.begin(), hist.end(), entry_less));
        // total momentum: local sums reduced (rounding differs with the rank count)
        Vec3 p = Vec3::Zero(), p_ref = Vec3::Zero();
        for (std::size_t i = 0; i < s.n_owned; ++i) p += mass_of(s, i) * s.velocity[i];
        for (std::size_t i = 0; i < n; ++i) p_ref += mass_of(ref, i) * ref.velocity[i];
        for (int c = 0; c < 3; ++c) CHECK(comm.sum(p[c]) == Approx(p_ref[c]).margin(1e-12));
    }
    if (comm.size() > 1) CHECK(comm.sum(moved) > static_cast<std::int64_t>(n));

    // Every field of every particle, bit for bit, and the exact momentum summed in id order.
    ParticleStore all = test::gather_owned(comm, s);
    const auto all_hist = test::gather(comm, hist);
    if (comm.rank() == 0) {
        REQUIRE(all.size() == n);
        std::size_t bad = 0;
        for (std::size_t i = 0; i < n; ++i)
            if (all.id[i] != static_cast<GlobalId>(i) ||
                !test::same_fields(all, i, ref, i, [](Sync) { return true; }))
                ++bad;
        CHECK(bad == 0);
        Vec3 p = Vec3::Zero(), p_ref = Vec3::Zero();
        for (std::size_t i = 0; i < n; ++i) {
            p += mass_of(all, i) * all.velocity[i];
            p_ref += mass_of(ref, i) * ref.velocity[i];
        }
        CHECK(p == p_ref);
        auto h = all_hist;
        std::sort(h.begin(), h.end(), entry_less);
        std::sort(ref_hist.begin(), ref_hist.end(), entry_less);
        REQUIRE(h.size() == ref_hist.size());
        std::size_t bad_h = 0;
        for (std::size_t k = 0; k < h.size(); ++k) bad_h += same_entry(h[k], ref_hist[k]) ? 0 : 1;
        CHECK(bad_h == 0);
    }
}

TEST_CASE("a particle jumps over several slabs in one migrate", "[parallel][migrate]") {
    const Comm comm(MPI_COMM_WORLD);
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    const int p = comm.size();
    ParticleStore s;
    // rank r owns one particle in the middle of its slab, then it teleports to slab p-1-r,
    // and one more that leaves the domain: below z_min -> rank 0, above z_max -> last rank.
    const Real mid_target = 0.5 * (dec.bounds()[static_cast<std::size_t>(p - 1 - comm.rank())] +
                                   dec.bounds()[static_cast<std::size_t>(p - comm.rank())]);
    push_particle(s, comm.rank(), 0, 0.01, Vec3(0, 0, mid_target), Vec3::Zero(), Vec3::Zero());
    push_particle(s, 100 + comm.rank(), 0, 0.01, Vec3(0, 0, comm.rank() % 2 == 0 ? -5.0 : 7.0),
                  Vec3::Zero(), Vec3::Zero());
    s.n_owned = 2;
    HistoryList hist(1);
    hist[0].owner = comm.rank();
    hist[0].partner = wall_partner(comm.rank());
    hist[0].state.impact = 42 + comm.rank();
    dec.migrate(s, hist);

    // expected: the particle of rank p-1-me, plus the out-of-domain ones that belong here
    std::vector<GlobalId> expect{p - 1 - comm.rank()};
    for (int r = 0; r < p; ++r) {
        const int owner = r % 2 == 0 ? 0 : p - 1;
        if (owner == comm.rank()) expect.push_back(100 + r);
    }
    std::sort(expect.begin(), expect.end());
    std::vector<GlobalId> got(s.id.begin(), s.id.end());
    std::sort(got.begin(), got.end());
    CHECK(got == expect);
    REQUIRE(hist.size() == 1);
    CHECK(hist[0].owner == p - 1 - comm.rank());
    CHECK(hist[0].partner == wall_partner(p - 1 - comm.rank()));
    CHECK(hist[0].state.impact == 42 + p - 1 - comm.rank());
}

TEST_CASE("migrate refuses ghosts and non-finite positions", "[parallel][migrate]") {
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    ParticleStore s;
    push_particle(s, 0, 0, 0.01, Vec3(0, 0, 0.5), Vec3::Zero(), Vec3::Zero());
    HistoryList hist;
    s.n_owned = 0; // one "ghost"
    CHECK_THROWS_AS(dec.migrate(s, hist), std::logic_error);
    // A lost ball on rank 0 only: every rank throws (none is left waiting in a collective).
    s.n_owned = 1;
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    if (rank == 0) s.position[0] = Vec3(0, 0, std::numeric_limits<Real>::quiet_NaN());
    CHECK_THROWS_AS(dec.migrate(s, hist), RunFailure);
}

TEST_CASE("slab bounds and owner_of", "[parallel][slab]") {
    const Comm comm(MPI_COMM_WORLD);
    SlabDecomposition dec(MPI_COMM_WORLD, -1.0, 3.0);
    const int p = comm.size();
    REQUIRE(dec.bounds().size() == static_cast<std::size_t>(p + 1));
    CHECK(dec.bounds().front() == -1.0);
    CHECK(dec.bounds().back() == 3.0);
    CHECK(dec.lo() == dec.bounds()[static_cast<std::size_t>(comm.rank())]);
    CHECK(dec.hi() == dec.bounds()[static_cast<std::size_t>(comm.rank() + 1)]);
    CHECK(dec.owner_of(-100.0) == 0);
    CHECK(dec.owner_of(-1.0) == 0);
    CHECK(dec.owner_of(3.0) == p - 1);
    CHECK(dec.owner_of(1e9) == p - 1);
    for (int r = 0; r < p; ++r) {
        CHECK(dec.owner_of(dec.bounds()[static_cast<std::size_t>(r)]) == r); // [lo, hi)
        CHECK(dec.owner_of(std::nextafter(dec.bounds()[static_cast<std::size_t>(r + 1)], -1e9)) ==
              r);
    }
    CHECK_THROWS_AS(SlabDecomposition(MPI_COMM_WORLD, 1.0, 1.0), InputError);
    CHECK_THROWS_AS(SlabDecomposition(MPI_COMM_WORLD, 0.0, std::numeric_limits<Real>::infinity()),
                    InputError);
}
