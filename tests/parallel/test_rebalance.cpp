#include "millwear/parallel/slab_decomposition.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "support.hpp"
#include <cmath>
#include <random>

using namespace mw;
using parallel::Comm;
using parallel::SlabDecomposition;

namespace {

/// Owned particles (round robin) with z = L u^4: most of the charge near z = 0. Cost 1..4.
ParticleStore skewed(const Comm& comm, std::size_t n, Real length) {
    ParticleStore s;
    for (std::size_t i = 0; i < n; ++i) {
        if (static_cast<int>(i % static_cast<std::size_t>(comm.size())) != comm.rank()) continue;
        std::mt19937_64 g(977 + i);
        const Real u = std::uniform_real_distribution<Real>(0, 1)(g);
        push_particle(s, static_cast<GlobalId>(i), 0, 0.01, Vec3(0, 0, length * std::pow(u, 4)),
                      Vec3::Zero(), Vec3::Zero());
    }
    s.n_owned = s.size();
    return s;
}

std::vector<Real> costs(const ParticleStore& s) {
    std::vector<Real> c(s.n_owned);
    for (std::size_t i = 0; i < s.n_owned; ++i) c[i] = static_cast<Real>(1 + s.id[i] % 4);
    return c;
}

std::vector<Real> z_of(const ParticleStore& s) {
    std::vector<Real> z(s.n_owned);
    for (std::size_t i = 0; i < s.n_owned; ++i) z[i] = s.position[i].z();
    return z;
}

/// Per-rank owned cost, gathered on every rank.
std::vector<Real> cost_per_rank(const Comm& comm, const ParticleStore& s) {
    std::vector<Real> c(static_cast<std::size_t>(comm.size()), 0.0);
    for (Real v : costs(s)) c[static_cast<std::size_t>(comm.rank())] += v;
    comm.sum_in_place(c);
    return c;
}

} // namespace

TEST_CASE("rebalance evens out a strongly skewed charge", "[parallel][rebalance]") {
    const Comm comm(MPI_COMM_WORLD);
    const Real length = 2.0, tol = 0.05, t_min = 1e-5;
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, length);
    ParticleStore s = skewed(comm, 4000, length);
    HistoryList hist;
    dec.migrate(s, hist);
    const auto before = cost_per_rank(comm, s);
    const Real mean = std::accumulate(before.begin(), before.end(), Real(0)) / comm.size();
    if (comm.size() > 1) CHECK(before.front() > 1.5 * mean); // really skewed before

    const bool changed = dec.rebalance(z_of(s), costs(s), t_min, tol);
    CHECK(changed == (comm.size() > 1));
    dec.migrate(s, hist);
    const auto after = cost_per_rank(comm, s);
    CHECK(std::accumulate(after.begin(), after.end(), Real(0)) == Approx(mean * comm.size()));
    for (Real c : after) CHECK(std::abs(c / mean - 1) <= tol);
    const auto cps = dec.cost_per_slab(z_of(s), costs(s));
    CHECK(cps == after);
    for (std::size_t r = 0; r + 1 < dec.bounds().size(); ++r)
        CHECK(dec.bounds()[r + 1] - dec.bounds()[r] >= t_min * (1 - 1e-12));
    CHECK(std::is_sorted(dec.bounds().begin(), dec.bounds().end()));
    // already balanced: nothing to do
    CHECK_FALSE(dec.rebalance(z_of(s), costs(s), t_min, tol));
    // same bounds on every rank, bit for bit
    std::vector<Real> lo(dec.bounds()), hi(dec.bounds());
    comm.min_in_place(lo);
    comm.max_in_place(hi);
    CHECK(lo == hi);
}

TEST_CASE("rebalance honours the minimum slab thickness", "[parallel][rebalance]") {
    const Comm comm(MPI_COMM_WORLD);
    const Real length = 2.0;
    const Real t_min = 0.9 * length / comm.size(); // binding: the skewed optimum wants thin slabs
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, length);
    ParticleStore s = skewed(comm, 2000, length);
    HistoryList hist;
    dec.migrate(s, hist);
    const bool changed = dec.rebalance(z_of(s), costs(s), t_min, 0.05);
    CHECK(changed == (comm.size() > 1));
    for (std::size_t r = 0; r + 1 < dec.bounds().size(); ++r)
        CHECK(dec.bounds()[r + 1] - dec.bounds()[r] >= t_min * (1 - 1e-12));
    CHECK(dec.bounds().front() == 0.0);
    CHECK(dec.bounds().back() == length);
    if (comm.size() > 1) CHECK(dec.bounds()[1] == Approx(t_min)); // the first slab is pinned
    dec.migrate(s, hist);
    CHECK(parallel::global_count(comm, s.n_owned) == 2000);
}

TEST_CASE("rebalance rejects bad arguments", "[parallel][rebalance]") {
    const Comm comm(MPI_COMM_WORLD);
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, 1.0);
    const std::vector<Real> z{0.1, 0.2}, c{1, 1}, c_bad{1, -1}, c_short{1};
    CHECK_THROWS_AS(dec.rebalance(z, c, 0.0, 0.05), InputError);
    CHECK_THROWS_AS(dec.rebalance(z, c, 1.0 / comm.size() + 1e-9, 0.05), InputError);
    CHECK_THROWS_AS(dec.rebalance(z, c, 0.01, 1.0), InputError);
    CHECK_THROWS_AS(dec.rebalance(z, c_bad, 0.01, 0.05), InputError);
    // a bad cost on one rank only still fails on all ranks
    CHECK_THROWS_AS(dec.rebalance(z, comm.rank() == 0 ? c_bad : c, 0.01, 0.05), InputError);
    CHECK_THROWS_AS(dec.rebalance(z, c_short, 0.01, 0.05), InputError);
    bool thrown = false;
    try {
        dec.rebalance(z, c, 2.0, 0.05);
    } catch (const InputError& e) {
        thrown = true;
        CHECK(e.key() == "min_thickness");
        CHECK(e.why().find("(0,") != std::string::npos);
        CHECK(e.why().find("use at most 0 ranks") != std::string::npos);
    }
    CHECK(thrown);
    // uniform charge, generous tolerance: no change
    std::vector<Real> zu, cu;
    for (int k = 0; k < 100; ++k) {
        const Real zz = (comm.rank() + (k + 0.5) / 100.0) / comm.size();
        zu.push_back(zz);
        cu.push_back(1.0);
    }
    CHECK_FALSE(dec.rebalance(zu, cu, 0.01, 0.05));
}

TEST_CASE("Comm reductions", "[parallel][comm]") {
    Comm comm(MPI_COMM_WORLD);
    const int p = comm.size(), r = comm.rank();
    CHECK(comm.sum(static_cast<Real>(r + 1)) == Approx(p * (p + 1) / 2.0));
    CHECK(comm.max(static_cast<Real>(r)) == p - 1);
    CHECK(comm.min(static_cast<Real>(r) + 0.5) == 0.5);
    CHECK(comm.sum(std::int64_t{1} << 40) == (std::int64_t{1} << 40) * p);
    CHECK(comm.max(static_cast<std::int64_t>(-r)) == 0);
    CHECK(comm.min(static_cast<std::int64_t>(-r)) == -(p - 1));
    CHECK(comm.sum(1) == p);
    CHECK(comm.sum(std::uint64_t{3}) == std::uint64_t{3} * static_cast<std::uint64_t>(p));
    std::vector<Real> v{1.0, static_cast<Real>(r)};
    comm.sum_in_place(v);
    CHECK(v[0] == p);
    CHECK(v[1] == p * (p - 1) / 2.0);
    std::vector<Real> w{static_cast<Real>(r), static_cast<Real>(-r)};
    comm.max_in_place(w);
    CHECK(w == std::vector<Real>{static_cast<Real>(p - 1), 0.0});
    CHECK(parallel::global_count(comm, 3) == 3 * p);
    Comm moved(std::move(comm));
    CHECK(moved.size() == p);
    CHECK(comm.get() == MPI_COMM_NULL);
    int cmp = 0;
    MPI_Comm_compare(moved.get(), MPI_COMM_WORLD, &cmp);
    CHECK(cmp == MPI_CONGRUENT); // a duplicate, not the same communicator
    moved.barrier();
}

TEST_CASE("Comm broadcast, gathers and reductions of spans", "[parallel][comm]") {
    Comm comm(MPI_COMM_WORLD);
    const int p = comm.size(), r = comm.rank();
    CHECK(comm.broadcast(std::int64_t{100} + r) == 100);
    CHECK(comm.broadcast(r * 2, p - 1) == 2 * (p - 1));
    const std::vector<int> each = comm.all_gather(3 * r);
    REQUIRE(each.size() == static_cast<std::size_t>(p));
    for (int q = 0; q < p; ++q) CHECK(each[static_cast<std::size_t>(q)] == 3 * q);
    // rank q gives q values q + 0.5: rank 0 none, the others in rank order
    const std::vector<Real> mine(static_cast<std::size_t>(r), r + 0.5);
    const std::vector<Real> all = comm.all_gatherv(std::span<const Real>(mine));
    REQUIRE(all.size() == static_cast<std::size_t>(p * (p - 1) / 2));
    std::size_t at = 0;
    for (int q = 0; q < p; ++q)
        for (int k = 0; k < q; ++k) CHECK(all[at++] == q + 0.5);
    Real lo[2] = {static_cast<Real>(r), static_cast<Real>(-r)};
    comm.min_in_place(std::span<Real>(lo));
    CHECK(lo[0] == 0);
    CHECK(lo[1] == -(p - 1));
    std::int64_t n[2] = {1, r};
    comm.sum_in_place(std::span<std::int64_t>(n));
    CHECK(n[0] == p);
    CHECK(n[1] == p * (p - 1) / 2);
    std::vector<Real> none;
    comm.sum_in_place(none); // no call: every rank passes an empty range
    CHECK(none.empty());
}

TEST_CASE("bounds restored for a restart", "[parallel][slab]") {
    const Comm comm(MPI_COMM_WORLD);
    const Real length = 2.0;
    SlabDecomposition dec(MPI_COMM_WORLD, 0.0, length);
    ParticleStore s = skewed(comm, 1000, length);
    HistoryList hist;
    dec.rebalance(z_of(s), costs(s), 1e-5, 0.05);
    SlabDecomposition resumed(MPI_COMM_WORLD, 0.0, length);
    resumed.set_bounds(dec.bounds());
    CHECK(resumed.bounds() == dec.bounds());
    CHECK(resumed.lo() == dec.lo());
    std::size_t differ = 0;
    for (Real z : z_of(s)) differ += resumed.owner_of(z) == dec.owner_of(z) ? 0 : 1;
    CHECK(differ == 0);

    std::vector<Real> b = dec.bounds();
    b.push_back(3.0);
    CHECK_THROWS_AS(resumed.set_bounds(b, "run.chk"), InputError);
    b = dec.bounds();
    b.back() = 2.5;
    CHECK_THROWS_AS(resumed.set_bounds(b), InputError);
    if (comm.size() > 1) {
        b = dec.bounds();
        b[1] = b[0]; // not increasing
        CHECK_THROWS_AS(resumed.set_bounds(b), InputError);
        b = dec.bounds();
        if (comm.rank() == 0) b[1] = std::nextafter(b[1], -1.0); // differs on one rank
        CHECK_THROWS_AS(resumed.set_bounds(b), InputError);
    }
    CHECK(resumed.bounds() == dec.bounds()); // unchanged by the failed calls
}
