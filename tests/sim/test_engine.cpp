// Engine-level verification: energy conservation and booking, rank-count independence,
// conservation through migration (issue 2, item 8).
#include "engine_fixtures.hpp"
#include "millwear/integrate/verlet.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <map>

using namespace mw;
using namespace mw::test;

namespace {

Real mechanical(const sim::EnergyState& e) { return e.kinetic + e.potential + e.stored; }

/// Positions of all particles gathered to every rank, ordered by id.
std::vector<Real> gather_positions(const sim::Engine& eng) {
    const ParticleStore& p = eng.particles();
    MPI_Comm comm = eng.comm();
    int size = 1;
    MPI_Comm_size(comm, &size);
    std::vector<Real> mine;
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        mine.push_back(static_cast<Real>(p.id[i]));
        for (int c = 0; c < 3; ++c) mine.push_back(p.position[i][c]);
    }
    int n = static_cast<int>(mine.size());
    std::vector<int> counts(static_cast<std::size_t>(size)), displs(counts.size(), 0);
    MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
    for (std::size_t r = 1; r < counts.size(); ++r) displs[r] = displs[r - 1] + counts[r - 1];
    std::vector<Real> all(static_cast<std::size_t>(displs.back() + counts.back()));
    MPI_Allgatherv(mine.data(), n, MPI_DOUBLE, all.data(), counts.data(), displs.data(),
                   MPI_DOUBLE, comm);
    std::vector<Real> out(all.size() / 4 * 3);
    for (std::size_t k = 0; k < all.size() / 4; ++k) {
        const auto id = static_cast<std::size_t>(all[4 * k]);
        for (int c = 0; c < 3; ++c) out[3 * id + static_cast<std::size_t>(c)] = all[4 * k + 1 + static_cast<std::size_t>(c)];
    }
    return out;
}

} // namespace

TEST_CASE("e = 1, mu = 0: a dense box of 512 spheres keeps its energy to 1e-4 over 1e5 steps",
          "[engine][energy]") {
    const Real r = 0.005;
    sim::EngineConfig cfg;
    cfg.law = steel_law(1.0, 0.0);
    cfg.dt = 0.01 * linear_scale(r); // the time step of this test: 1/100 of 2 sqrt(m/k_n)
    auto init = lattice(8, 8, 8, r, 1.02, 0.5, 7);
    const Real a = 8 * 2 * r * 1.02;
    cfg.z_min = 0;
    cfg.z_max = a;
    sim::Engine eng(MPI_COMM_WORLD, cfg, sim::Walls(box_walls(a, a, a)), init);
    const Real e0 = mechanical(eng.energy());
    Real worst = 0;
    for (int block = 0; block < 20; ++block) {
        eng.run(5000);
        worst = std::max(worst, std::abs(mechanical(eng.energy()) - e0) / e0);
    }
    INFO("dt = " << cfg.dt << " s, worst relative drift " << worst);
    CHECK(eng.step_count() == 100000);
    CHECK(worst < 1e-4);
    CHECK(eng.global_count() == 512);
}

TEST_CASE("with damping the booked dissipation equals the loss of mechanical energy to 1e-3",
          "[engine][energy]") {
    const Real r = 0.005;
    for (const auto tensile : {contact::Tensile::clamp, contact::Tensile::allow}) {
        sim::EngineConfig cfg;
        cfg.law = steel_law(0.5, 0.3, tensile);
        cfg.dt = 0.01 * linear_scale(r); // 1/100 of 2 sqrt(m/k_n)
        auto init = lattice(8, 8, 8, r, 1.02, 0.5, 11);
        const Real a = 8 * 2 * r * 1.02;
        cfg.z_min = 0;
        cfg.z_max = a;
        sim::Engine eng(MPI_COMM_WORLD, cfg, sim::Walls(box_walls(a, a, a)), init);
        const sim::EnergyState s0 = eng.energy();
        eng.run(20000);
        const sim::EnergyState s1 = eng.energy();
        const Real lost = mechanical(s0) - mechanical(s1);
        const Real booked = s1.dissipated - s0.dissipated;
        INFO("lost " << lost << " J, booked " << booked << " J");
        CHECK(booked > 0.1 * lost); // the run dissipated a real share of its energy
        CHECK(std::abs(lost - booked) / booked < 1e-3);
    }
}

TEST_CASE("1 rank and N ranks give the same positions after 100 steps of a dense 2000-ball bed",
          "[engine][mpi]") {
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    const Real r = 0.005;
    sim::EngineConfig cfg;
    cfg.law = steel_law(0.5, 0.3);
    cfg.dt = 0.1 * linear_scale(r);
    auto init = lattice(10, 10, 20, r, 1.001, 0.8, 3, 0.2);
    const Real a = 10 * 2 * r * 1.001, c = 20 * 2 * r * 1.001;
    cfg.z_min = 0;
    cfg.z_max = c;
    cfg.rebalance_every = 1;
    sim::Engine par(MPI_COMM_WORLD, cfg, sim::Walls(box_walls(a, a, c)), init);
    par.run(100);
    const std::vector<Real> xp = gather_positions(par);
    // The reference: the same scene on one rank (every rank computes it alone).
    sim::Engine ser(MPI_COMM_SELF, cfg, sim::Walls(box_walls(a, a, c)), init);
    ser.run(100);
    const std::vector<Real> xs = gather_positions(ser);
    REQUIRE(xp.size() == xs.size());
    Real worst = 0;
    for (std::size_t k = 0; k < xp.size(); ++k) worst = std::max(worst, std::abs(xp[k] - xs[k]));
    INFO("largest position difference " << worst << " m; rebuilds " << par.rebuilds());
    CHECK(worst <= 1e-9 * c);
    CHECK(par.global_count() == 2000);
}

TEST_CASE("particle count and momentum are conserved through migration over 1e5 steps",
          "[engine][mpi][migration]") {
    const Real r = 0.004;
    sim::EngineConfig cfg;
    cfg.law = steel_law(0.7, 0.3);
    cfg.gravity = Vec3::Zero();
    cfg.dt = 0.1 * linear_scale(r);
    cfg.rebalance_every = 5;
    // A clump whose balls fly along z through the slab boundaries, colliding as they go.
    auto init = lattice(6, 6, 12, r, 1.05, 0.3, 5);
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<Real> u(-1.0, 1.0);
    for (auto& p : init) p.velocity.z() += 2.0 * u(rng);
    cfg.z_min = -0.05;
    cfg.z_max = 0.15;
    geometry::StaticWalls none;
    sim::Engine eng(MPI_COMM_WORLD, cfg, sim::Walls(none), init);
    auto momentum = [&] {
        const ParticleStore& p = eng.particles();
        std::vector<Real> v(4, 0.0);
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            for (int c = 0; c < 3; ++c) v[static_cast<std::size_t>(c)] += p.mass[i] * p.velocity[i][c];
            v[3] += p.mass[i] * p.velocity[i].norm();
        }
        MPI_Allreduce(MPI_IN_PLACE, v.data(), 4, MPI_DOUBLE, MPI_SUM, eng.comm());
        return v;
    };
    const auto p0 = momentum();
    Real worst = 0;
    for (int block = 0; block < 20; ++block) {
        eng.run(5000);
        REQUIRE(eng.global_count() == static_cast<std::int64_t>(init.size()));
        const auto p1 = momentum();
        for (int c = 0; c < 3; ++c)
            worst = std::max(worst, std::abs(p1[static_cast<std::size_t>(c)] - p0[static_cast<std::size_t>(c)]) / p0[3]);
    }
    INFO("momentum drift " << worst << " of sum |p|; rebuilds " << eng.rebuilds());
    CHECK(worst < 1e-12);
    CHECK(eng.rebuilds() > 10);
}
