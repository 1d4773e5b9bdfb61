// Hertz-Mindlin verified through the real velocity Verlet integrator: undamped maximum overlap and
// contact duration against Hertz theory, velocity-independent restitution of the Tsuji damping,
// critical_time_scale, and the energy split.
#include <catch2/catch.hpp>

#include "dem_support.hpp"
#include <cmath>
#include <stdexcept>
#include <tuple>
#include <vector>

using namespace mw;
using contact::HertzMindlinLaw;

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
Impact hertz_head_on(Real e, Real r0, Real r1, Real v, int n_steps,
                     TensileMode t = TensileMode::clamp) {
    auto cfg = test::one_material(ContactModel::hertz, t, e, 0.3);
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
    out.booked = d.booked_impact + d.booked_abrasion + d.booked_quadrature;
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
        const Impact allow = hertz_head_on(e, 0.01, 0.02, 2.0, 20000, TensileMode::allow);
        CHECK(allow.restitution == Approx(e).margin(2e-4));
        // energy: booked impact energy = kinetic energy lost
        const Impact fine = hertz_head_on(e, 0.01, 0.015, 1.0, 20000);
        CHECK(fine.booked == Approx(fine.ke_loss).epsilon(1e-6));
    }
}

namespace {

struct Oblique {
    Real e_n = 0;   ///< measured normal restitution
    Real dv_t = 0;  ///< loss of tangential velocity [m/s]
    Real omega = 0; ///< final spin, sign such that > 0 rolls forward [rad/s]
    /// (impact + quadrature) / normal kinetic energy lost - 1
    Real normal = 0;
    /// abrasion / tangential (and rotational) kinetic energy lost
    Real tangential = 0;
    /// (impact + abrasion + quadrature) / kinetic energy lost - 1: the balance's residual
    Real residual = 0;
    int stick = 0; ///< steps with F_n > 0 that did not slide
};

Oblique hertz_oblique(Real e, Real mu, Real vn, Real vt, int n_steps) {
    const Real r = 0.01, rho = 7800;
    auto cfg = test::one_material(ContactModel::hertz, TensileMode::clamp, e, mu);
    auto d = test::make_dem<HertzMindlinLaw>(cfg);
    d.plane = true;
    const Real m = test::sphere_mass(rho, r);
    test::add_ball(d.p, r, rho, Vec3(0, r, 0), Vec3(vt, -vn, 0));
    const Real e_wall = d.params.e_star; // one material: the wall is steel too
    const Real d_max = std::pow(15 * m * vn * vn / (16 * e_wall * std::sqrt(r)), 0.4);
    d.dt = 2.9432 * d_max / vn / n_steps;
    const Real ken0 = 0.5 * m * vn * vn, ket0 = d.kinetic() - ken0;
    Oblique o;
    while (d.contacts_ended == 0) {
        const auto s = d.step();
        if (s.in_contact && s.result.f_n > 0 && !s.result.sliding) ++o.stick;
    }
    o.e_n = d.p.velocity[0].y() / vn;
    o.dv_t = vt - d.p.velocity[0].x();
    o.omega = -d.p.omega[0].z();
    const Real ken = 0.5 * m * d.p.velocity[0].y() * d.p.velocity[0].y();
    const Real ket = d.kinetic() - ken;
    o.normal = (d.booked_impact + d.booked_quadrature) / (ken0 - ken) - 1;
    o.tangential = d.booked_abrasion / (ket0 - ket);
    o.residual =
        (d.booked_impact + d.booked_abrasion + d.booked_quadrature) / (ken0 + ket0 - d.kinetic()) -
        1;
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
    CHECK(el.tangential == Approx(1).epsilon(1e-8)); // the friction work is all that is lost
    // with Tsuji damping the consistent reset sticks for a few steps while loading (the damping
    // C_t ~ delta^{1/4} changes faster than the history): the friction impulse stays below the
    // Coulomb limit (measured 6 % below for e = 0.6, docs/contact.md). The normal books close.
    // The booked abrasion (friction work and the sticking dashpot, docs/physics.md §4) exceeds the
    // tangential energy lost: while C_t |v_t| > mu F_n the reset stores -(F_t + C_t v_t)/S_t, an
    // elastic energy the bodies never gave, and the sticking steps hand it to them. The energy
    // balance shows that energy as its residual (docs/contact.md §7); the books that took the
    // spring's work as the leftover closed it to 2e-9.
    for (Real e : {0.6, 0.9}) {
        const Oblique d = hertz_oblique(e, mu, vn, vt, 20000);
        INFO("e = " << e << ", stuck steps " << d.stick << ", abrasion / tangential loss "
                    << d.tangential << ", booked / lost - 1 " << d.residual);
        CHECK(d.dv_t < mu * (1 + d.e_n) * vn);
        CHECK(d.dv_t > 0.9 * mu * (1 + d.e_n) * vn);
        CHECK(d.omega == Approx(5 * d.dv_t / (2 * r)).epsilon(1e-6)); // torque = r x friction
        CHECK(std::abs(d.normal) < 1e-6);
        CHECK(d.tangential > (e < 0.7 ? 1.3 : 1.01)); // measured 1.46 and 1.018
        CHECK(d.residual > (e < 0.7 ? 0.2 : 0.01));   // measured 0.25 and 0.015
    }
}

TEST_CASE("critical_time_scale", "[contact][table]") {
    auto lin = test::one_material(ContactModel::linear, TensileMode::clamp, 0.5, 0.3);
    const Real m = test::sphere_mass(7800, 0.005);
    const contact::BallSize steel{0, m, 0.005};
    const auto scale = [](const contact::LawConfig& cfg, std::vector<contact::BallSize> balls,
                          std::vector<TypeId> walls,
                          Real v) { return contact::critical_time_scale(cfg, balls, walls, v); };
    CHECK(scale(lin, {steel}, {}, 1.0) == Approx(2 * std::sqrt(m / 4.0e5)));
    // 1 mm steel ball: m = 3.2673e-5 kg, 2 sqrt(m/k) = 1.8078e-5 s (hand-computed)
    CHECK(scale(lin, {{0, test::sphere_mass(7800, 0.001), 0.001}}, {}, 1.0) ==
          Approx(1.8076e-5).epsilon(1e-4));

    // Hertz: the duration of the smallest ball pair equals the simulated undamped contact duration
    auto hz = test::one_material(ContactModel::hertz, TensileMode::clamp, 1.0, 0.3);
    for (Real v : {0.5, 2.0}) {
        const Real tc = scale(hz, {steel}, {}, v);
        const Impact im = hertz_head_on(1.0, 0.005, 0.005, v, 4000);
        CHECK(im.duration == Approx(tc).epsilon(5e-3));
    }
    // the closed form 2.868 (m*^2 / (R* E*^2 v))^{1/5}
    const Real es = hz.materials[0].youngs_modulus / (2 * (1 - 0.09));
    CHECK(contact::hertz_contact_time(es, m / 2, 0.0025, 2.0) ==
          Approx(2.868 * std::pow(m * m / 4 / (0.0025 * es * es * 2.0), 0.2)).epsilon(1e-4));

    // Only pairs that can meet count. A stiffer material that no ball and no wall is made of
    // changes nothing; a rigid wall (E = 1e20) enters through its E* with the ball (m* = m,
    // R* = r), never through the wall-wall pair (E* = 5.5e19 Pa).
    hz.materials.push_back({"rigid", 1.0e300, 1.0e20, 0.3});
    hz.pairs = {{0.3, 1.0}, {0.5, 0.8}, {0.5, 0.8}, {0.9, 0.6}};
    CHECK(scale(hz, {steel}, {}, 2.0) ==
          Approx(scale(test::one_material(ContactModel::hertz, TensileMode::clamp, 1.0, 0.3),
                       {steel}, {}, 2.0)));
    const Real es_wall = 1 / ((1 - 0.09) / 2.0e11 + (1 - 0.09) / 1.0e20);
    const Real t_wall = contact::hertz_contact_time(es_wall, m, 0.005, 2.0);
    CHECK(scale(hz, {steel}, {1}, 2.0) == Approx(t_wall));
    CHECK(scale(hz, {steel}, {1, 1}, 2.0) == Approx(t_wall));
    // the ball-wall contact (E* about 2 x that of two steel balls, m* and R* 2 x) is the shorter
    CHECK(t_wall < scale(hz, {steel}, {}, 2.0));
    CHECK(t_wall >
          1e3 * contact::hertz_contact_time(1.0e20 / (2 * (1 - 0.09)), m / 2, 0.0025, 2.0));
    // two ball materials: the stiffer pair of those that meet
    hz.materials[1].density = 7800;
    const contact::BallSize hard{1, m, 0.005};
    CHECK(scale(hz, {steel, hard}, {}, 2.0) ==
          Approx(contact::hertz_contact_time(1.0e20 / (2 * (1 - 0.09)), m / 2, 0.0025, 2.0)));

    CHECK_THROWS_AS(scale(hz, {}, {}, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(scale(hz, {{0, 0.0, 0.005}}, {}, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(scale(hz, {{0, m, -1.0}}, {}, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(scale(hz, {steel}, {}, 0.0), std::invalid_argument);
    CHECK_THROWS_AS(scale(hz, {{7, m, 0.005}}, {}, 1.0), std::invalid_argument);
    CHECK_THROWS_AS(scale(hz, {steel}, {7}, 1.0), std::invalid_argument);
}
