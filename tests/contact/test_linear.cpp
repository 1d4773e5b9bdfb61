// Linear spring-dashpot-slider verified through the real velocity Verlet integrator against
// closed forms: restitution (allow and clamp), sliding -> rolling, oblique gross-sliding impulse,
// and the energy split.
#include <catch2/catch.hpp>

#include "dem_support.hpp"
#include <cmath>
#include <utility>
#include <vector>

using namespace mw;
using contact::LinearLaw;

namespace {

struct HeadOn {
    Real restitution = 0; ///< separation speed / approach speed
    Real ke_loss = 0;     ///< kinetic energy before - after [J]
    Real booked = 0;      ///< sum of d_impact + d_abrasion + d_quadrature [J]
    Real booked_abrasion = 0;
};

/// Two balls approaching along x with relative speed v_app; dt = (undamped half period) / steps.
HeadOn head_on(TensileMode tensile, Real e, Real r0, Real rho0, Real r1, Real rho1, Real v_app,
               int steps) {
    auto cfg = test::one_material(ContactModel::linear, tensile, e, 0.3);
    auto d = test::make_dem<LinearLaw>(cfg);
    const Real m0 = test::sphere_mass(rho0, r0), m1 = test::sphere_mass(rho1, r1);
    // zero total momentum; start just touching
    test::add_ball(d.p, r0, rho0, Vec3::Zero(), Vec3(v_app * m1 / (m0 + m1), 0, 0));
    test::add_ball(d.p, r1, rho1, Vec3(r0 + r1, 0, 0), Vec3(-v_app * m0 / (m0 + m1), 0, 0));
    const Real m_eff = m0 * m1 / (m0 + m1);
    d.dt = pi * std::sqrt(m_eff / cfg.k_n) / steps;
    const Real ke0 = d.kinetic();
    for (int k = 0; k < 10 * steps && d.contacts_ended == 0; ++k) d.step();
    REQUIRE(d.contacts_ended == 1);
    HeadOn h;
    h.restitution = (d.p.velocity[1].x() - d.p.velocity[0].x()) / v_app;
    h.ke_loss = ke0 - d.kinetic();
    h.booked = d.booked_impact + d.booked_abrasion + d.booked_quadrature;
    h.booked_abrasion = d.booked_abrasion;
    return h;
}

} // namespace

TEST_CASE("linear head-on, tensile allow: restitution equals e", "[contact][linear]") {
    for (Real e : {0.1, 0.3, 0.5, 0.7, 0.9}) {
        // equal balls, then unequal radii and densities (m1/m0 = 8 * 0.5 = 4)
        const HeadOn a = head_on(TensileMode::allow, e, 0.01, 7800, 0.01, 7800, 1.0, 20000);
        const HeadOn b = head_on(TensileMode::allow, e, 0.01, 7800, 0.02, 3900, 2.0, 20000);
        INFO("e = " << e);
        CHECK(a.restitution == Approx(e).margin(1e-4));
        CHECK(b.restitution == Approx(e).margin(1e-4));
        // a head-on pair books no abrasion
        CHECK(a.booked_abrasion == 0);
    }
}

TEST_CASE("linear head-on, tensile clamp: effective restitution matches the closed form",
          "[contact][linear]") {
    Real previous = 0;
    for (Real e : {0.02, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95}) {
        const Real closed = contact::linear_clamped_restitution(e);
        const HeadOn a = head_on(TensileMode::clamp, e, 0.01, 7800, 0.01, 7800, 1.0, 20000);
        const HeadOn b = head_on(TensileMode::clamp, e, 0.01, 7800, 0.02, 3900, 0.5, 20000);
        INFO("e = " << e << ", closed form " << closed);
        CHECK(a.restitution == Approx(closed).margin(2e-4));
        CHECK(b.restitution == Approx(closed).margin(2e-4));
        // the clamp removes the tensile pull: separation is faster than with `allow`
        CHECK(a.restitution > e);
        CHECK(a.restitution > previous);
        previous = a.restitution;
    }
    // the documented table (docs/contact.md), 4 decimals
    const std::vector<std::pair<Real, Real>> table = {
        {0.1, 0.2527}, {0.3, 0.3971}, {0.5, 0.5503}, {0.7, 0.7182}, {0.9, 0.9020}};
    for (auto [e, ec] : table)
        CHECK(contact::linear_clamped_restitution(e) == Approx(ec).margin(5e-5));
}

TEST_CASE("linear head-on: booked impact energy equals the kinetic energy lost",
          "[contact][linear][energy]") {
    // The dissipation is booked with the end-of-step velocity of Verlet's kick (docs/contact.md
    // §7): the books close to round-off at a fine step and stay within 0.3 % at the thesis' coarse
    // step (dt = 2 sqrt(m/k)/10, 11 steps per contact) for e = 0.2, where booking C v^2 dt with the
    // half-step velocity alone would be 18 % off.
    for (TensileMode t : {TensileMode::allow, TensileMode::clamp})
        for (Real e : {0.2, 0.5, 0.8}) {
            INFO("e = " << e << ", clamp = " << (t == TensileMode::clamp));
            const HeadOn fine = head_on(t, e, 0.01, 7800, 0.015, 7800, 1.0, 20000);
            CHECK(fine.booked == Approx(fine.ke_loss).epsilon(1e-6));
            CHECK(fine.booked_abrasion == 0);
            if (e < 0.3) { // strong damping, where the quadrature matters most
                const HeadOn coarse = head_on(t, e, 0.01, 7800, 0.015, 7800, 1.0, 11);
                CHECK(coarse.booked == Approx(coarse.ke_loss).epsilon(3e-3));
            }
        }
}

TEST_CASE("sphere sliding on a plane ends rolling at 5/7 v0", "[contact][linear]") {
    auto cfg = test::one_material(ContactModel::linear, TensileMode::clamp, 0.5, 0.3);
    auto d = test::make_dem<LinearLaw>(cfg);
    d.plane = true;
    d.gravity = Vec3(0, -9.81, 0);
    const Real r = 0.01, rho = 7800, m = test::sphere_mass(rho, r), v0 = 1.0;
    const Real delta_eq = m * 9.81 / cfg.k_n; // static overlap: starts in equilibrium
    test::add_ball(d.p, r, rho, Vec3(0, r - delta_eq, 0), Vec3(v0, 0, 0));
    d.dt = 2.0e-6;
    const Real t_slide = 2 * v0 / (7 * 0.3 * 9.81); // rigid-body sliding time
    const int n = static_cast<int>(3 * t_slide / d.dt);
    int sliding_steps = 0;
    for (int k = 0; k < n; ++k) sliding_steps += d.step().result.sliding ? 1 : 0;
    CHECK(d.contacts_ended == 0);
    CHECK(d.p.velocity[0].x() == Approx(5.0 / 7.0 * v0).epsilon(1e-3));
    CHECK(-d.p.omega[0].z() * r == Approx(5.0 / 7.0 * v0).epsilon(1e-3));
    // it slid for about the rigid-body sliding time, then stuck
    CHECK(sliding_steps * d.dt == Approx(t_slide).epsilon(2e-2));
}

TEST_CASE("oblique impact in gross sliding: rigid-body impulse solution", "[contact][linear]") {
    for (TensileMode t : {TensileMode::clamp, TensileMode::allow}) {
        const Real e = 0.5, mu = 0.2, r = 0.01, rho = 7800, vn = 1.0, vt = 3.0;
        auto cfg = test::one_material(ContactModel::linear, t, e, mu);
        auto d = test::make_dem<LinearLaw>(cfg);
        d.plane = true;
        const Real m = test::sphere_mass(rho, r);
        test::add_ball(d.p, r, rho, Vec3(0, r, 0), Vec3(vt, -vn, 0));
        d.dt = pi * std::sqrt(m / cfg.k_n) / 20000;
        const Real ke0 = d.kinetic();
        bool always_sliding = true;
        while (d.contacts_ended == 0) {
            const auto s = d.step();
            if (s.in_contact && s.result.f_n > 0)
                always_sliding = always_sliding && s.result.sliding;
        }
        REQUIRE(always_sliding);
        const Real e_n = d.p.velocity[0].y() / vn; // measured normal restitution
        const Real expect_e = t == TensileMode::clamp ? contact::linear_clamped_restitution(e) : e;
        INFO("clamp = " << (t == TensileMode::clamp));
        CHECK(e_n == Approx(expect_e).margin(2e-4));
        if (t == TensileMode::clamp) {
            // the friction impulse is mu times the normal impulse m (1 + e') v_n
            CHECK(vt - d.p.velocity[0].x() == Approx(mu * (1 + e_n) * vn).epsilon(1e-3));
            CHECK(-d.p.omega[0].z() == Approx(5 * mu * (1 + e_n) * vn / (2 * r)).epsilon(1e-3));
        } else {
            // with `allow` friction acts only while F_n > 0 (cap mu max(F_n, 0)): the friction
            // impulse is mu times the positive part of the normal impulse, m (1 + e_clamp) v_n
            const Real e_c = contact::linear_clamped_restitution(e);
            CHECK(vt - d.p.velocity[0].x() == Approx(mu * (1 + e_c) * vn).epsilon(1e-3));
            CHECK(-d.p.omega[0].z() == Approx(5 * mu * (1 + e_c) * vn / (2 * r)).epsilon(1e-3));
        }
        CHECK(d.p.velocity[0].z() == 0);
        // energy: in gross sliding impact + abrasion = kinetic energy lost; nothing unbooked
        CHECK(d.booked_impact + d.booked_abrasion == Approx(ke0 - d.kinetic()).epsilon(1e-6));
        CHECK(std::abs(d.booked_quadrature) < 1e-12);
    }
}

TEST_CASE("energy split with sticking and sliding: booked + stored = kinetic energy lost",
          "[contact][linear][energy]") {
    // Two spinning balls in an oblique collision: the contact sticks and slides in turn.
    // Velocity Verlet's discrete energy balance is exact in its own terms: the work booked through
    // step n equals the kinetic energy lost up to the half-step velocity v_{n+3/2}, and the normal
    // spring's energy is the "shadow" k delta_{n+1} delta_{n+2} / 2 (docs/contact.md §7). Both are
    // obtained from a copy of the store advanced by one more first_half(). The tangential spring's
    // energy is taken from its state, k_t |xi|^2 / 2.
    for (Real mu : {0.05, 0.3, 5.0}) {
        auto cfg = test::one_material(ContactModel::linear, TensileMode::clamp, 0.4, mu);
        auto d = test::make_dem<LinearLaw>(cfg);
        const Real r = 0.01, rho = 7800, m = test::sphere_mass(rho, r);
        test::add_ball(d.p, r, rho, Vec3(0, 0, 0), Vec3(1.0, 0.5, 0.1), Vec3(10, -20, 30));
        test::add_ball(d.p, r, rho, Vec3(2 * r * 0.8, 2 * r * 0.6, 0), Vec3(-0.5, 0, 0),
                       Vec3(0, 15, -40));
        d.dt = pi * std::sqrt(m / 2 / cfg.k_n) / 20000;
        const Real ke0 = d.kinetic();
        Real worst_slide = 0, worst_stick = 0;
        int stick = 0, slide = 0;
        while (d.contacts_ended == 0) {
            const auto s = d.step();
            if (!s.in_contact) continue;
            (s.result.sliding ? slide : stick)++;
            ParticleStore ahead = d.p; // one more half kick and drift
            integrate::first_half(ahead, d.dt, d.gravity);
            contact::ContactFrame next{};
            const Real delta_next = d.frame(ahead, next) ? next.overlap : 0;
            const Real lost = ke0 - integrate::kinetic_energy(ahead);
            const Real shadow_n = 0.5 * cfg.k_n * s.overlap * delta_next;
            const Real booked = d.booked_impact + d.booked_abrasion + d.booked_quadrature;
            // sliding from first touch: nothing goes into the tangential spring
            if (stick == 0)
                worst_slide = std::max(worst_slide, std::abs(booked + shadow_n - lost) / ke0);
            // sticking from first touch: the work the bodies put into the tangential spring is its
            // energy k_t |xi|^2 / 2 (to O(dt): the work is k_t xi . v_t dt, the energy's change
            // k_t xi . v_t dt - k_t |v_t|^2 dt^2 / 2)
            if (slide == 0) {
                const Real stored_t = s.stored - s.stored_normal;
                worst_stick =
                    std::max(worst_stick, std::abs(booked + shadow_n + stored_t - lost) / ke0);
            }
        }
        // after the collision: what impact, abrasion and quadrature do not book is the energy
        // the tangential spring took and did not give back (released by the slips and at
        // separation, without friction work: docs/physics.md §4's abrasion does not count it)
        const Real unbooked =
            (ke0 - d.kinetic()) - (d.booked_impact + d.booked_abrasion + d.booked_quadrature);
        INFO("mu = " << mu << ", sticking steps " << stick << ", sliding steps " << slide
                     << ", unbooked " << unbooked / ke0 << " of the kinetic energy");
        CHECK(worst_slide < 1e-6);
        CHECK(worst_stick < 1e-4);
        if (mu > 1) CHECK(stick > 10000);
        if (mu < 0.1) {
            CHECK(stick == 0);
            CHECK(std::abs(unbooked) < 1e-6 * ke0);
        } else {
            CHECK(unbooked > 0);
            CHECK(unbooked < 1e-3 * ke0); // measured 6.4e-5 (mu = 0.3) and 3.8e-4 (mu = 5)
        }
        CHECK(d.booked_abrasion > 0);
        // linear momentum is conserved by the pair forces
        const Vec3 p = mass_of(d.p, 0) * d.p.velocity[0] + mass_of(d.p, 1) * d.p.velocity[1];
        CHECK((p - m * Vec3(0.5, 0.5, 0.1)).norm() < 1e-12);
    }
}

TEST_CASE("a spinning ball bouncing to rest on a plane under gravity: the books close",
          "[contact][linear][energy]") {
    // six bounces, then a resting rolling contact: gravity's share of the kick is not seen by the
    // law (second order in dt), and the tangential spring keeps some of the energy it took in the
    // bounces (released later without friction work; docs/contact.md §7): measured -1.3e-3 at 22
    // and 2.0e-4 at 110 steps per contact
    for (auto [n, tol] : {std::pair{22, 3e-3}, std::pair{110, 5e-4}}) {
        auto cfg = test::one_material(ContactModel::linear, TensileMode::clamp, 0.5, 0.3);
        auto d = test::make_dem<LinearLaw>(cfg);
        d.plane = true;
        d.gravity = Vec3(0, -9.81, 0);
        const Real r = 0.01, m = test::sphere_mass(7800, r);
        test::add_ball(d.p, r, 7800, Vec3(0, r + 0.002, 0), Vec3(0.3, 0, 0), Vec3(0, 0, 20));
        d.dt = pi * std::sqrt(m / cfg.k_n) / n;
        const Real e0 = d.kinetic() + d.potential();
        test::StepInfo last;
        for (int k = 0; k < static_cast<int>(0.5 / d.dt); ++k) last = d.step();
        REQUIRE(last.in_contact);
        CHECK(d.contacts_started > 3);
        const Real lost = e0 - (d.kinetic() + d.potential() + last.stored);
        const Real booked = d.booked_impact + d.booked_abrasion + d.booked_quadrature;
        INFO(n << " steps per contact, booked / lost - 1 = " << booked / lost - 1);
        CHECK(booked == Approx(lost).epsilon(tol));
        CHECK(d.booked_abrasion > 0);
    }
}
