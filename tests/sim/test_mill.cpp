// Mill scenes through the engine (issues 3 and 4): a ball in a lifter pocket turns with the mill
// and loads the lifter with the expected force; a charge centrifuges at 180 % of critical speed;
// balls are conserved over a revolution; power from torque equals power from dissipation.
#include "millwear/charge/charge.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/sim/results.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "engine_fixtures.hpp"
#include <cmath>
#include <memory>
#include <stdexcept>

using namespace mw;
using namespace mw::test;

namespace {

/// A small mill: radius R, length L, n square lifters of side a, lifter 0's leading edge at
/// theta0 (deg); ball material 0, liner material 1.
sim::Walls small_mill(Real R, Real L, int n, Real a, Real theta0_deg, Real omega) {
    liner::MillConfig mc;
    mc.radius = R;
    mc.length = L;
    mc.n_lifters = n;
    mc.theta0_deg = theta0_deg;
    mc.shell_material = mc.end_wall_material = mc.lifter_material = 1;
    mc.clearance = 0.01;
    liner::GridOptions go;
    go.segments = 8;
    return sim::Walls(sim::MillWalls{
        liner::MillLiner(mc, liner::make_grid(liner::rectangle_profile(a, a), L, go)), omega, 0});
}

contact::LawConfig ball_liner_law(Real mu_bb, Real e_bb, Real mu_bw, Real e_bw) {
    contact::LawConfig law = steel_law(e_bb, mu_bb);
    law.materials.push_back({"liner", 7800.0, 2.0e11, 0.3});
    law.pairs = {{mu_bb, e_bb}, {mu_bw, e_bw}, {mu_bw, e_bw}, {mu_bw, e_bw}};
    return law;
}

Real critical_omega(Real D, Real d) {
    return 2 * pi * 42.3 / std::sqrt(D - d) / 60;
}

std::vector<sim::ParticleInit> charge_of(int count, Real d, Real R, Real L, Real free_radius) {
    charge::ChargeRequest req;
    req.sizes = {{d, 1.0}};
    req.count = count;
    std::vector<sim::ParticleInit> init;
    for (const auto& b : charge::place(req, {R, L, free_radius}))
        init.push_back({b.position, Vec3::Zero(), Vec3::Zero(), b.radius, 0});
    return init;
}

Real mill_angle(Real x, Real y) {
    Real t = std::atan2(-x, y);
    return t < 0 ? t + 2 * pi : t;
}

} // namespace

TEST_CASE("a ball in a lifter pocket turns rigidly with the mill and presses the lifter with its "
          "weight",
          "[mill][lifter]") {
    // Frictionless, so the load is statically determinate: the radial face of the lifter and the
    // shell share the ball's weight as the force balance below says.
    const Real R = 0.275, L = 0.02, a = 0.022, r = 0.008;
    const Real omega = 0.05 * critical_omega(2 * R, 2 * r);
    const Real theta0 = 170.0;
    sim::EngineConfig cfg;
    cfg.law = ball_liner_law(0.0, 0.5, 0.0, 0.3);
    cfg.dt = 0.1 * linear_scale(r);
    cfg.z_min = 0;
    cfg.z_max = L;
    cfg.gravity = Vec3(0, -9.81, 0);
    const sim::Walls walls = small_mill(R, L, 4, a, theta0, omega);
    // The ball sits on the shell just ahead of lifter 0's leading face.
    const Real rho = R - r - 1e-5;
    const Real th = (theta0 + 1.0) * pi / 180 + r / rho;
    std::vector<sim::ParticleInit> init{
        {Vec3(-rho * std::sin(th), rho * std::cos(th), L / 2), Vec3::Zero(), Vec3::Zero(), r, 0}};
    sim::Engine eng(MPI_COMM_WORLD, cfg, walls, init);
    eng.set_recording(true);
    const Real m = ball_mass(7800.0, r);

    // Turn until the leading edge is at 200 deg; from then on the ball must keep its place in
    // the mill frame up to 265 deg (past 270 deg the radial face tilts and the frictionless ball
    // slides off it).
    auto lead_deg = [&] { return theta0 + eng.time() * omega * 180 / pi; };
    auto mill_frame_angle = [&] {
        const ParticleStore& p = eng.particles();
        Real v[2] = {0, 0};
        if (p.n_owned == 1) {
            v[0] = mill_angle(p.position[0].x(), p.position[0].y()) * 180 / pi - lead_deg();
            v[1] = 1;
        }
        MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
        return v[0];
    };
    while (lead_deg() < 200.0) eng.run(1000);
    const Real rel0 = mill_frame_angle();
    Real worst = 0;
    while (lead_deg() < 265.0) {
        eng.run(1000);
        worst = std::max(worst, std::abs(mill_frame_angle() - rel0));
    }
    INFO("ball ahead of the leading edge by " << rel0 << " deg; drift " << worst << " deg");
    CHECK(rel0 > 0);
    CHECK(worst < 0.05); // about 0.2 mm at the shell

    // Lifter 0's recorded force per degree of its centre angle against the quasi-static load.
    const sim::Ledger& led = eng.ledger();
    std::vector<Real> ft(360), fn(360);
    for (int d = 0; d < 360; ++d) {
        const auto k = static_cast<std::size_t>(d);
        Real v[2] = {led.lifter_ft_sum[k], led.lifter_fn_sum[k]};
        MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
        const auto n = static_cast<Real>(led.lifter_samples[k]);
        ft[k] = n > 0 ? v[0] / n : std::nan("");
        fn[k] = n > 0 ? v[1] / n : std::nan("");
    }
    const sim::MillWalls* mill = walls.mill();
    REQUIRE(mill != nullptr);
    const liner::MillLiner& ln = mill->liner;
    const Real centre_offset = (theta0 * pi / 180) - sim::lifter_centre_angle(ln, 0, 0.0);
    // Balance of the ball at rest in the mill frame, the shell's normal at the ball centre being
    // delta = rel0 ahead of the face: N = -m g (sin theta_l + cos theta_l tan delta) (the
    // centripetal term cancels).
    const Real delta = rel0 * pi / 180;
    for (int centre_deg : {205, 230, 250, 262}) {
        const Real tc = (centre_deg + 0.5) * pi / 180, tl = tc + centre_offset;
        const Real N = -m * 9.81 * (std::sin(tl) + std::cos(tl) * std::tan(delta));
        const Real ft_expected = N * std::cos(tl - tc);
        const Real fn_expected = -N * std::sin(tc - tl);
        INFO("centre angle " << centre_deg << " deg: F_t "
                             << ft[static_cast<std::size_t>(centre_deg)] << " N, expected "
                             << ft_expected << " N");
        CHECK(ft[static_cast<std::size_t>(centre_deg)] == Approx(ft_expected).epsilon(0.02));
        CHECK(fn[static_cast<std::size_t>(centre_deg)] ==
              Approx(fn_expected).margin(0.02 * std::abs(ft_expected)));
    }
}

TEST_CASE("at 180 % of critical speed the charge centrifuges", "[mill][speed]") {
    const Real R = 0.1, L = 0.03, d = 0.008;
    const Real omega = 1.8 * critical_omega(2 * R, d);
    sim::EngineConfig cfg;
    cfg.law = ball_liner_law(0.3, 0.5, 0.4, 0.4);
    cfg.dt = 0.1 * linear_scale(d / 2);
    cfg.z_min = 0;
    cfg.z_max = L;
    const sim::Walls walls = small_mill(R, L, 8, 0.01, 0.0, omega);
    const auto init = charge_of(150, d, R, L, walls.mill()->liner.wall_free_radius());
    sim::Engine eng(MPI_COMM_WORLD, cfg, walls, init);
    const Real rev = 2 * pi / omega;
    eng.run(static_cast<std::int64_t>(3 * rev / cfg.dt));
    // Centrifuged: every ball is pressed into the outer ring (on the shell or on a lifter top),
    // and the charge as a whole turns with the shell: its angular momentum about the axis over its
    // moment of inertia is close to omega. (Balls may still slide a little inside their pockets:
    // friction 0.4 cannot hold a ball against the tangential pull of gravity at 1.8 x N_c.)
    const ParticleStore& p = eng.particles();
    Real acc[4] = {0, 0, 0, 0}; // outer, count, L_z, I_z
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        const Vec3 x = p.position[i];
        const Real rr = std::hypot(x.x(), x.y());
        if (rr > R - 0.01 - 0.75 * d) acc[0] += 1;
        acc[1] += 1;
        acc[2] += mass_of(p, i) * (x.x() * p.velocity[i].y() - x.y() * p.velocity[i].x());
        acc[3] += mass_of(p, i) * rr * rr;
    }
    MPI_Allreduce(MPI_IN_PLACE, acc, 4, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    INFO(acc[0] << " of " << acc[1] << " balls in the outer ring; charge turns at "
                << acc[2] / acc[3] / omega << " omega");
    CHECK(acc[1] == 150);
    // Which few balls are still off the ring after 3 revolutions is a chaotic sample: 149 of 150
    // with a 0.2 r Verlet skin, 147 of 150 on 2 ranks with 0.8 r (the skin changes only the
    // summation order); a charge that does not centrifuge keeps most of its balls inside.
    CHECK(acc[0] / acc[1] >= 0.97);
    CHECK(acc[2] / acc[3] > 0.95 * omega);
}

TEST_CASE("balls are conserved over a revolution and power from torque equals power from "
          "dissipation at steady state",
          "[mill][mpi][power]") {
    const Real R = 0.1, L = 0.03, d = 0.008;
    const Real omega = 0.75 * critical_omega(2 * R, d);
    sim::EngineConfig cfg;
    cfg.law = ball_liner_law(0.3, 0.5, 0.4, 0.4);
    cfg.dt = 0.1 * linear_scale(d / 2);
    cfg.z_min = 0;
    cfg.z_max = L;
    const sim::Walls walls = small_mill(R, L, 8, 0.01, 0.0, omega);
    const auto init = charge_of(250, d, R, L, walls.mill()->liner.wall_free_radius());
    sim::Engine eng(MPI_COMM_WORLD, cfg, walls, init);
    const Real rev = 2 * pi / omega;
    const auto per_rev = static_cast<std::int64_t>(rev / cfg.dt);
    eng.run(2 * per_rev); // settle
    REQUIRE(eng.global_count() == 250);
    const sim::EnergyState e0 = eng.energy();
    eng.set_recording(true);
    for (int q = 0; q < 8; ++q) {
        eng.run(per_rev / 2);
        REQUIRE(eng.global_count() == 250);
    }
    const sim::EnergyState e1 = eng.energy();
    const sim::Ledger& led = eng.ledger();
    Real v[2] = {led.rec_torque_time, 0};
    for (int k = 0; k < sim::n_contact_kinds; ++k)
        v[1] += led.rec_impact[static_cast<std::size_t>(k)] +
                led.rec_abrasion[static_cast<std::size_t>(k)];
    MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    const Real p_torque = omega * v[0] / led.rec_time;
    const Real p_diss = v[1] / led.rec_time;
    INFO("power from torque " << p_torque << " W, from dissipation " << p_diss << " W");
    CHECK(p_torque > 0);
    CHECK(std::abs(p_torque - p_diss) / p_torque < 0.02);
    INFO("energy balance error " << sim::energy_balance_error(e0, e1));
    CHECK(std::abs(sim::energy_balance_error(e0, e1)) < 0.02);
}

namespace {
/// The [walls] tests' scene: 250 balls of 8 mm tumbling at 75 % of critical in a mill of R = 0.1 m
/// and L = 0.03 m with 8 lifters, with or without the engine's wall candidates.
std::unique_ptr<sim::Engine> tumbling_mill(bool candidates, const sim::Bookkeeping& book = {}) {
    const Real R = 0.1, L = 0.03, d = 0.008;
    const Real omega = 0.75 * critical_omega(2 * R, d);
    const sim::Walls walls = small_mill(R, L, 8, 0.01, 0.0, omega);
    const auto init = charge_of(250, d, R, L, walls.mill()->liner.wall_free_radius());
    sim::EngineConfig cfg;
    cfg.law = ball_liner_law(0.3, 0.5, 0.4, 0.4);
    cfg.dt = 0.1 * linear_scale(d / 2);
    cfg.z_min = 0;
    cfg.z_max = L;
    cfg.wall_candidates = candidates;
    cfg.book = book;
    return std::make_unique<sim::Engine>(MPI_COMM_WORLD, cfg, walls, init);
}
} // namespace

TEST_CASE("each record of the run tally switches off on its own, and the others keep their bits",
          "[mill][mpi][tally]") {
    // All records on (per ball and per size class too), then each optional record off alone:
    // the motion and every other record are the same bits, and the one switched off books
    // nothing.
    sim::Bookkeeping all;
    all.ball_energies = true;
    all.ball_classes = {0.008, 0.004};
    const auto run = [](const sim::Bookkeeping& book) {
        auto eng = tumbling_mill(true, book);
        eng->run(500);
        eng->set_recording(true);
        eng->run(1000);
        return eng;
    };
    const auto ref = run(all);
    const sim::Ledger& lr = ref->ledger();
    const auto tally = ref->tally().records();
    REQUIRE(tally.facets);
    REQUIRE(tally.balls);
    REQUIRE(tally.size_classes);
    REQUIRE(tally.lifter_forces);
    REQUIRE(tally.spectra);
    for (int off = 0; off < 5; ++off) {
        sim::Bookkeeping b = all;
        if (off == 0) b.facet_energies = false;
        if (off == 1) b.lifter_forces = false;
        if (off == 2) b.spectra = false;
        if (off == 3) b.ball_energies = false;
        if (off == 4) b.ball_classes.clear();
        INFO("record switched off: " << off);
        const auto eng = run(b);
        const sim::Ledger& l = eng->ledger();
        const ParticleStore &p = eng->particles(), &q = ref->particles();
        REQUIRE(p.n_owned == q.n_owned);
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            REQUIRE(p.position[i] == q.position[i]);
            REQUIRE(p.velocity[i] == q.velocity[i]);
        }
        CHECK(l.impact == lr.impact);
        CHECK(l.abrasion == lr.abrasion);
        CHECK(l.quadrature == lr.quadrature);
        CHECK(l.rec_impact == lr.rec_impact);
        CHECK(l.rec_torque_time == lr.rec_torque_time);
        CHECK(l.drive_work == lr.drive_work);
        CHECK((off == 0 ? l.facet_impact.empty() : l.facet_impact == lr.facet_impact));
        CHECK((off == 1 ? l.lifter_fn_sum.empty() : l.lifter_fn_sum == lr.lifter_fn_sum));
        CHECK((off == 2 ? l.events_ball_ball + l.events_ball_wall == 0
                        : l.events_ball_ball == lr.events_ball_ball &&
                              l.spectrum_ball_wall.counts == lr.spectrum_ball_wall.counts));
        CHECK((off == 3 ? p.e_impact.empty() : p.e_impact == q.e_impact));
        CHECK((off == 4 ? l.ball_impact.empty() : l.ball_impact == lr.ball_impact));
    }
    // the records that were on booked something (on this rank's share of the charge)
    Real sums[3] = {0, 0, 0};
    for (Real e : lr.facet_impact) sums[0] += e;
    for (Real f : lr.lifter_fn_sum) sums[1] += std::abs(f);
    sums[2] = static_cast<Real>(lr.events_ball_ball + lr.events_ball_wall);
    MPI_Allreduce(MPI_IN_PLACE, sums, 3, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    CHECK(sums[0] > 0);
    CHECK(sums[1] > 0);
    CHECK(sums[2] > 0);
}

TEST_CASE("the wall loop over the wall candidates gives bitwise the result of the loop over every "
          "ball",
          "[mill][mpi][walls]") {
    // A tumbling charge against shell, lifters and end walls, recorded: positions, velocities,
    // forces, the booked energies and the lifter forces after 3,000 steps (many rebuilds and
    // candidate refreshes) are the same bits with and without the candidate list.
    const auto run = [](bool candidates) {
        auto eng = tumbling_mill(candidates);
        eng->run(1500);
        eng->set_recording(true);
        eng->run(1500);
        return eng;
    };
    const auto with = run(true), without = run(false);
    const ParticleStore &a = with->particles(), &b = without->particles();
    REQUIRE(a.n_owned == b.n_owned);
    REQUIRE(with->rebuilds() == without->rebuilds());
    REQUIRE(with->rebuilds() >= 5);
    for (std::size_t i = 0; i < a.n_owned; ++i) {
        REQUIRE(a.id[i] == b.id[i]);
        REQUIRE(a.position[i] == b.position[i]);
        REQUIRE(a.velocity[i] == b.velocity[i]);
        REQUIRE(a.omega[i] == b.omega[i]);
        REQUIRE(a.force[i] == b.force[i]);
    }
    const sim::Ledger &la = with->ledger(), &lb = without->ledger();
    for (int k = 0; k < sim::n_contact_kinds; ++k) {
        CHECK(la.rec_impact[static_cast<std::size_t>(k)] ==
              lb.rec_impact[static_cast<std::size_t>(k)]);
        CHECK(la.rec_abrasion[static_cast<std::size_t>(k)] ==
              lb.rec_abrasion[static_cast<std::size_t>(k)]);
    }
    CHECK(la.rec_torque_time == lb.rec_torque_time);
    CHECK(la.lifter_fn_sum == lb.lifter_fn_sum);
    CHECK(la.facet_impact == lb.facet_impact);
    Real lifter_impact =
        la.rec_impact[static_cast<std::size_t>(sim::kind_index(geometry::WallKind::lifter))];
    MPI_Allreduce(MPI_IN_PLACE, &lifter_impact, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    CHECK(lifter_impact > 0); // the lifters were hit
}

TEST_CASE("the wall candidates follow a change of the liner between steps", "[mill][mpi][walls]") {
    // Lifters worn between two runs of steps (the wear cycle's set_heights): with and without
    // the candidate list the engine gives bitwise the same state after the change.
    const auto run = [](bool candidates) {
        auto eng = tumbling_mill(candidates);
        eng->set_recording(true);
        eng->run(1500);
        liner::MillLiner* ln = eng->mill_liner();
        if (ln == nullptr) throw std::logic_error("the test's scene has no mill liner");
        std::vector<Real> worn = ln->grid().h;
        for (Real& h : worn) h *= 0.5;
        ln->set_heights(worn);
        eng->run(1500);
        return eng;
    };
    const auto with = run(true), without = run(false);
    const ParticleStore &a = with->particles(), &b = without->particles();
    REQUIRE(a.n_owned == b.n_owned);
    for (std::size_t i = 0; i < a.n_owned; ++i) {
        REQUIRE(a.id[i] == b.id[i]);
        REQUIRE(a.position[i] == b.position[i]);
        REQUIRE(a.velocity[i] == b.velocity[i]);
        REQUIRE(a.force[i] == b.force[i]);
    }
    CHECK(with->ledger().facet_impact == without->ledger().facet_impact);
    CHECK(with->ledger().lifter_fn_sum == without->ledger().lifter_fn_sum);
}
