// Collision-event spectra count every event once (issue 4): balls thrown at a plane and at each
// other in pairs, with gravity off, each touch exactly once.
#include <catch2/catch.hpp>
#include <mpi.h>

#include "engine_fixtures.hpp"

using namespace mw;
using namespace mw::test;

TEST_CASE("the impact spectra count each collision event exactly once", "[engine][spectra]") {
    const Real r = 0.005;
    sim::EngineConfig cfg;
    cfg.law = steel_law(0.5, 0.3);
    cfg.gravity = Vec3::Zero();
    cfg.dt = 0.02 * linear_scale(r);
    cfg.z_min = 0;
    cfg.z_max = 1.0;
    cfg.book.spectra_e_min = 1e-12;
    geometry::StaticWalls plane;
    plane.add_plane(Vec3(0, 0, 0), Vec3(0, 1, 0), 0);
    std::vector<sim::ParticleInit> init;
    // 7 balls falling onto the plane, spread along z (so they are spread over the ranks)
    for (int k = 0; k < 7; ++k)
        init.push_back(
            {Vec3(0, 2 * r, 0.05 + 0.12 * k), Vec3(0, -0.5 - 0.1 * k, 0), Vec3::Zero(), r, 0});
    // 5 head-on pairs well above the plane
    for (int k = 0; k < 5; ++k) {
        const Real z = 0.08 + 0.18 * k;
        init.push_back({Vec3(-2 * r, 0.2, z), Vec3(0.4, 0, 0), Vec3::Zero(), r, 0});
        init.push_back({Vec3(2 * r, 0.2, z), Vec3(-0.4, 0, 0), Vec3::Zero(), r, 0});
    }
    sim::Engine eng(MPI_COMM_WORLD, cfg, sim::Walls(plane), init);
    eng.set_recording(true);
    // long enough for every ball to hit and separate, too short to reach anything else
    eng.run(static_cast<std::int64_t>(0.05 / cfg.dt));
    const sim::Ledger& L = eng.ledger();
    std::int64_t v[4] = {L.spectrum_ball_wall.total(), L.spectrum_ball_ball.total(),
                         L.events_ball_wall, L.events_ball_ball};
    MPI_Allreduce(MPI_IN_PLACE, v, 4, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
    CHECK(v[0] == 7);
    CHECK(v[1] == 5);
    CHECK(v[2] == 7);
    CHECK(v[3] == 5);
}
