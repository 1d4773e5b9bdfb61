// Hertz-Mindlin verified through the real velocity Verlet integrator: undamped maximum overlap and
// contact duration against Hertz theory, velocity-independent restitution of the Tsuji damping,
// critical_time_scale, and the energy split.
#include "millwear/core/error.hpp"

#include <catch2/catch.hpp>

#include "dem_support.hpp"
#include <cmath>
#include <tuple>

using namespace mw;
using contact::HertzMindlinLaw;
using contact::Model;
using contact::Tensile;

namespace {

struct Impact {
    Real max_overlap = 0;
    Real duration = 0;
    Real restitution = 0;
    Real ke_loss = 0;
    Real booked = 0;
};

/// Head-on pair of equal steel balls (r, 7800 kg/m^3) with relative speed v; n_steps per
/// undamped contact duration estimate.
Impact hertz_head_on(Real e, Real r0, Real r1, Real v, int n_steps, Tensile t = Tensile::clamp) {
    auto cfg = test::one_material(Model::hertz, t, e, 0.3);
    auto d = test::make_dem<HertzMindlinLaw>(cfg);
    const Real rho = 7800, m0 = test::sphere_mass(rho, r0), m1 = test::sphere_mass(rho, r1);
    test::add_ball(d.p, r0, rho, Vec3::Zero(), Vec3(v * m1 / (m0 + m1), 0, 0));
    test::add_ball(d.p, r1, rho, Vec3(r0 + r1, 0, 0), Vec3(-v * m0 / (m0 + m1), 0, 0));
    // the time scale of the smallest ball pair is 2^(1/5) shorter than ours at most: use ours
    const Real m_eff = m0 * m1 / (m0 + m1), r_eff = r0 * r1 / (r0 + r1);
    const Real es = d.params.e_star;
    const Real d_max = std::pow(15 * m_eff * v * v / (16 * es * std::sqrt(r_eff)), 0.4);
    d.dt = 2.9432 * d_max / v / n_steps;
    const Real ke0 = d.kinetic();
    Impact out;
    int steps_in_contact = 0;
    for (int k = 0; k < 10 * n_steps && d.contacts_ended == 0; ++k) {
        const auto s = d.step();
        if (s.in_contact) {
            ++steps_in_contact;
            out.max_overlap = std::max(out.max_overlap, s.overlap);
        }
    }
    REQUIRE(d.contacts_ended == 1);
    out.duration = steps_in_contact * d.dt;
    out.restitution = (d.p.velocity[1].x() - d.p.velocity[0].x()) / v;
    out.ke_loss = ke0 - d.kinetic();
    out.booked = d.booked_impact + d.booked_abrasion + d.booked_spring;
    return out;
}

} // namespace

TEST_CASE("Hertz undamped head-on impact: maximum overlap and duration", "[contact][hertz]") {
    const Real e_star = 2.0e11 / (2 * (1 - 0.3 * 0.3));
    for (auto [r0, r1, v] :
         {std::tuple{0.01, 0.01, 1.0}, std::tuple{0.005, 0.02, 3.0}, std::tuple{0.02, 0.02, 0.2}}) {
        const Real rho = 7800, m0 = test::sphere_mass(rho, r0), m1 = test::sphere_mass(rho, r1);
        const Real m_eff = m0 * m1 / (m0 + m1), r_eff = r0 * r1 / (r0 + r1);
        const Real d_max = std::pow(15 * m_eff * v * v / (16 * e_star * std::sqrt(r_eff)), 0.4);
        const Real t_c = 2.9432 * d_max / v;
        const Impact im = hertz_head_on(1.0, r0, r1, v, 4000);
        INFO("r0 " << r0 << " r1 " << r1 << " v " << v);
        CHECK(im.max_overlap == Approx(d_max).epsilon(5e-3));
        CHECK(im.duration == Approx(t_c).epsilon(5e-3));
        // elastic: the relative speed is recovered, no energy booked
        CHECK(im.restitution == Approx(1.0).epsilon(1e-6));
        CHECK(im.booked == 0);
    }
}

TEST_CASE("Hertz with Tsuji damping: restitution independent of the impact speed",
          "[contact][hertz]") {
    Real previous = 0;
    for (Real e : {0.2, 0.5, 0.8}) {
        const Impact slow = hertz_head_on(e, 0.01, 0.01, 0.1, 4000);
        const Impact fast = hertz_head_on(e, 0.01, 0.01, 3.0, 4000);
        INFO("e = " << e << ": measured " << slow.restitution << " and " << fast.restitution);
        CHECK(slow.restitution == Approx(fast.restitution).epsilon(2e-3));
        CHECK(slow.restitution > previous);
        CHECK(slow.restitution < 1);
        previous = slow.restitution;
        // Observed (and reproduced by an independent RK4 integration, docs/contact.md): with this
        // Tsuji coefficient the Hertz pair has restitution e with `allow`, and with `clamp` the
        // same effective restitution as the clamped linear law.
        CHECK(slow.restitution == Approx(contact::linear_clamped_restitution(e)).margin(2e-4));
        const Impact allow = hertz_head_on(e, 0.01, 0.02, 2.0, 20000, Tensile::allow);
        CHECK(allow.restitution == Approx(e).margin(2e-4));
        // energy: booked impact energy = kinetic energy lost
        const Impact fine = hertz_head_on(e, 0.01, 0.015, 1.0, 20000);
        CHECK(fine.booked == Approx(fine.ke_loss).epsilon(1e-6));
    }
}

namespace {

struct Oblique {
    Real e_n = 0;    ///< measured normal restitution
    Real dv_t = 0;   ///< loss of tangential velocity [m/s]
    Real omega = 0;  ///< final spin, sign such that > 0 rolls forward [rad/s]
    Real energy = 0; ///< (booked impact + abrasion + spring work) / kinetic energy lost - 1
    int stick = 0;   ///< steps with F_n > 0 that did not slide
};

Oblique hertz_oblique(Real e, Real mu, Real vn, Real vt, int n_steps) {
    const Real r = 0.01, rho = 7800;
    auto cfg = test::one_material(Model::hertz, Tensile::clamp, e, mu);
    auto d = test::make_dem<HertzMindlinLaw>(cfg);
    d.plane = true;
    const Real m = test::sphere_mass(rho, r);
    test::add_ball(d.p, r, rho, Vec3(0, r, 0), Vec3(vt, -vn, 0));
    const Real e_wall = d.params.e_star; // one material: the wall is steel too
    const Real d_max = std::pow(15 * m * vn * vn / (16 * e_wall * std::sqrt(r)), 0.4);
    d.dt = 2.9432 * d_max / vn / n_steps;
    const Real ke0 = d.kinetic();
    Oblique o;
    while (d.contacts_ended == 0) {
        const auto s = d.step();
        if (s.in_contact && s.result.f_n > 0 && !s.result.sliding) ++o.stick;
    }
    o.e_n = d.p.velocity[0].y() / vn;
    o.dv_t = vt - d.p.velocity[0].x();
    o.omega = -d.p.omega[0].z();
    o.energy = (d.booked_impact + d.booked_abrasion + d.booked_spring) / (ke0 - d.kinetic()) - 1;
    return o;
}

} // namespace

TEST_CASE("Hertz oblique impact in gross sliding and energy split", "[contact][hertz][energy]") {
    const Real mu = 0.15, r = 0.01, vn = 1.0, vt = 2.0;
    // elastic normal law: the contact slides throughout and the rigid-body impulse solution holds
    const Oblique el = hertz_oblique(1.0, mu, vn, vt, 20000);
    CHECK(el.stick == 0);
    CHECK(el.e_n == Approx(1.0).epsilon(1e-6));
    CHECK(el.dv_t == Approx(mu * (1 + el.e_n) * vn).epsilon(1e-3));
    CHECK(el.omega == Approx(5 * mu * (1 + el.e_n) * vn / (2 * r)).epsilon(1e-3));
    // with Tsuji damping the consistent reset sticks for a few steps while loading (the damping
    // C_t ~ delta^{1/4} changes faster than the history): the friction impulse stays below the
    // Coulomb limit (measured 6 % below for e = 0.6, docs/contact.md) and the books still close
    for (Real e : {0.6, 0.9}) {
        const Oblique d = hertz_oblique(e, mu, vn, vt, 20000);
        INFO("e = " << e << ", stuck steps " << d.stick);
        CHECK(d.dv_t < mu * (1 + d.e_n) * vn);
        CHECK(d.dv_t > 0.9 * mu * (1 + d.e_n) * vn);
        CHECK(d.omega == Approx(5 * d.dv_t / (2 * r)).epsilon(1e-6)); // torque = r x friction
        CHECK(std::abs(d.energy) < 1e-8);                             // measured 2e-9
    }
}

TEST_CASE("critical_time_scale", "[contact][table]") {
    auto lin = test::one_material(Model::linear, Tensile::clamp, 0.5, 0.3);
    const Real m = test::sphere_mass(7800, 0.005);
    CHECK(contact::critical_time_scale(lin, m, 0.005, 1.0) == Approx(2 * std::sqrt(m / 4.0e5)));
    // 1 mm steel ball: m = 3.2673e-5 kg, 2 sqrt(m/k) = 1.8078e-5 s (hand-computed)
    CHECK(contact::critical_time_scale(lin, test::sphere_mass(7800, 0.001), 0.001, 1.0) ==
          Approx(1.8076e-5).epsilon(1e-4));

    // Hertz: the duration of the smallest pair equals the simulated undamped contact duration
    auto hz = test::one_material(Model::hertz, Tensile::clamp, 1.0, 0.3);
    for (Real v : {0.5, 2.0}) {
        const Real tc = contact::critical_time_scale(hz, m, 0.005, v);
        const Impact im = hertz_head_on(1.0, 0.005, 0.005, v, 4000);
        CHECK(im.duration == Approx(tc).epsilon(5e-3));
    }
    // the stiffest pair of materials sets it: adding a softer material changes nothing
    hz.materials.push_back({"rubber", 1100.0, 1.0e7, 0.45});
    hz.pairs = {{0.3, 1.0}, {0.5, 0.8}, {0.5, 0.8}, {0.9, 0.6}};
    CHECK(contact::critical_time_scale(hz, m, 0.005, 2.0) ==
          Approx(contact::critical_time_scale(
              test::one_material(Model::hertz, Tensile::clamp, 1.0, 0.3), m, 0.005, 2.0)));
    CHECK_THROWS_AS(contact::critical_time_scale(hz, 0.0, 0.005, 1.0), InputError);
    CHECK_THROWS_AS(contact::critical_time_scale(hz, m, -1.0, 1.0), InputError);
    CHECK_THROWS_AS(contact::critical_time_scale(hz, m, 0.005, 0.0), InputError);
}
