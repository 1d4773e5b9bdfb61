// The energy books of the engine against closed forms (issue 24, items 8 and 9): one ball and a
// plane through the real Engine at the case default time step, dt = 0.1 x 2 sqrt(m/k_n) (thesis
// 3.8, f = 10). The balance is drive work = kinetic + potential + stored + impact + abrasion +
// quadrature, its residual what no term books (docs/contact.md §7).
#include "millwear/contact/table.hpp"
#include "millwear/sim/results.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "engine_fixtures.hpp"
#include <cmath>
#include <functional>
#include <limits>

using namespace mw;
using namespace mw::test;

namespace {

constexpr Real r = 0.005; // ball radius [m]
const Real m = ball_mass(7800.0, r);

/// One steel ball (radius r) and a plane through the origin with unit normal `n`, the law of
/// steel_law(e, mu) (k_n = 4e5, k_t = 3e5 N/m, C_t = 0.75 C_n), dt = f x 2 sqrt(m/k_n).
struct OneBall {
    sim::Engine eng;
    OneBall(Real e, Real mu, Real f, const Vec3& n, const Vec3& gravity, const sim::ParticleInit& p,
            contact::LawConfig law_in = {})
        : eng(make(e, mu, f, n, gravity, p, std::move(law_in))) {}
    static sim::Engine make(Real e, Real mu, Real f, const Vec3& n, const Vec3& gravity,
                            const sim::ParticleInit& p, contact::LawConfig law) {
        sim::EngineConfig cfg;
        cfg.law = law.materials.empty() ? steel_law(e, mu) : std::move(law);
        cfg.gravity = gravity;
        cfg.dt = f * linear_scale(r);
        cfg.z_min = -0.05;
        cfg.z_max = 0.05;
        geometry::StaticWalls w;
        w.add_plane(Vec3::Zero(), n, 0);
        return sim::Engine(MPI_COMM_WORLD, cfg, sim::Walls(std::move(w)), {p});
    }
    /// The ball's position, velocity and angular velocity, from the rank that owns it.
    void state(Vec3& x, Vec3& v, Vec3& w) const {
        const ParticleStore& s = eng.particles();
        Real a[9];
        for (Real& q : a) q = -std::numeric_limits<Real>::infinity();
        if (s.n_owned == 1)
            for (int c = 0; c < 3; ++c) {
                a[c] = s.position[0][c];
                a[3 + c] = s.velocity[0][c];
                a[6 + c] = s.omega[0][c];
            }
        MPI_Allreduce(MPI_IN_PLACE, a, 9, MPI_DOUBLE, MPI_MAX, eng.comm());
        x = Vec3(a[0], a[1], a[2]);
        v = Vec3(a[3], a[4], a[5]);
        w = Vec3(a[6], a[7], a[8]);
    }
};

sim::ParticleInit ball(const Vec3& x, const Vec3& v, const Vec3& w = Vec3::Zero()) {
    return {x, v, w, r, 0};
}

/// Contact-point slip speed of a sphere on the plane y = 0 (no spin about y): v_x + omega_z r.
Real slip(const Vec3& v, const Vec3& w) {
    return v.x() + w.z() * r;
}

/// Normal damping constants of the linear law for a ball on a wall (m* = m).
struct Normal {
    Real zeta, omega0, s, t_star, e_c;
    explicit Normal(Real e) {
        zeta = contact::damping_ratio(e);
        omega0 = std::sqrt(4.0e5 / m);
        s = std::sqrt(1 - zeta * zeta);
        t_star = (pi - std::atan2(2 * zeta * s, 1 - 2 * zeta * zeta)) / (omega0 * s);
        e_c = contact::linear_clamped_restitution(e);
    }
};

/// Simpson's rule of f over [a, b] with n (even) intervals.
Real simpson(const std::function<Real(Real)>& f, Real a, Real b, int n) {
    const Real h = (b - a) / n;
    Real s = f(a) + f(b);
    for (int k = 1; k < n; ++k) s += (k % 2 == 1 ? 4 : 2) * f(a + k * h);
    return s * h / 3;
}

} // namespace

TEST_CASE("a head-on impact books the closed-form impact energy and nothing else",
          "[engine][energy]") {
    // Clamped linear law: the ball leaves with e_c = linear_clamped_restitution(e), and the
    // normal element dissipates (1 - e_c^2) m v0^2 / 2. At the case default dt the impact energy
    // is within 4 % of it (the restitution of the discrete oscillator is a few % high) and
    // converges at first order; the books of this isolated contact (impact against the kinetic
    // energy lost) close to 2 % and at second order: the normal spring's quadrature at the step
    // of separation, a residual of the balance.
    const Real v0 = 1.0;
    for (const Real e : {0.2, 0.5, 0.8}) {
        const Normal nm(e);
        const Real closed = (1 - nm.e_c * nm.e_c) * 0.5 * m * v0 * v0;
        Real err[3], books[3];
        int k = 0;
        for (const Real f : {0.1, 0.05, 0.025}) {
            OneBall b(e, 0.3, f, Vec3::UnitY(), Vec3::Zero(), ball(Vec3(0, r, 0), Vec3(0, -v0, 0)));
            const sim::EnergyState e0 = b.eng.energy();
            b.eng.run(static_cast<std::int64_t>(std::ceil(2e-3 / b.eng.dt())));
            const sim::EnergyState e1 = b.eng.energy();
            Vec3 x, v, w;
            b.state(x, v, w);
            err[k] = e1.impact / closed - 1;
            books[k] = e1.impact / (e0.kinetic - e1.kinetic) - 1;
            INFO("e = " << e << ", dt_fraction " << f << ": impact " << e1.impact
                        << " J, closed form " << closed << " J, restitution " << v.y() / v0
                        << " (closed form " << nm.e_c << "), impact / kinetic energy lost - 1 "
                        << books[k] << ", quadrature " << e1.quadrature << " J");
            CHECK(v.y() > 0);
            CHECK(std::abs(err[k]) < 0.05);
            CHECK(std::abs(books[k]) < 0.025);
            CHECK(e1.abrasion == 0);
            CHECK(e1.quadrature <= 0);
            CHECK(-e1.quadrature < 1e-3 * e1.impact);
            ++k;
        }
        CHECK(std::abs(err[2]) < 0.4 * std::abs(err[0]));     // first order: 0.25
        CHECK(std::abs(books[2]) < 0.1 * std::abs(books[0])); // second order: 0.0625
    }
}

TEST_CASE("sliding to rolling: the friction work is m v0^2 / 7", "[engine][energy]") {
    // A ball resting on a plane (at its equilibrium overlap m g / k_n), launched sliding without
    // spin at v0: friction brings it to rolling at 5/7 v0 and takes m v0^2 / 7, all of it booked
    // as abrasion (to half a step of friction power at the start: first order in dt).
    const Real g = 9.81, v0 = 1.0, mu = 0.3;
    Real err[2];
    int k = 0;
    for (const Real f : {0.1, 0.05}) {
        OneBall b(0.5, mu, f, Vec3::UnitY(), Vec3(0, -g, 0),
                  ball(Vec3(0, r - m * g / 4.0e5, 0), Vec3(v0, 0, 0)));
        const sim::EnergyState e0 = b.eng.energy();
        b.eng.run(static_cast<std::int64_t>(std::ceil(0.2 / b.eng.dt()))); // 2 v0/(7 mu g) = 0.05 s
        const sim::EnergyState e1 = b.eng.energy();
        Vec3 x, v, w;
        b.state(x, v, w);
        err[k] = (e1.abrasion - e0.abrasion) / (m * v0 * v0 / 7) - 1;
        INFO("dt_fraction " << f << ": abrasion " << e1.abrasion - e0.abrasion << " J, m v0^2/7 "
                            << m * v0 * v0 / 7 << " J, v " << v.x() << " m/s");
        CHECK(v.x() == Approx(5.0 / 7.0 * v0).epsilon(1e-6));
        CHECK(std::abs(err[k]) < 5e-4); // measured -2.1e-4
        CHECK(e1.impact - e0.impact < 1e-9 * m * v0 * v0);
        ++k;
    }
    CHECK(std::abs(err[1]) < 0.6 * std::abs(err[0]));
}

TEST_CASE("oblique impact in gross sliding: impact and abrasion against the impulse solution",
          "[engine][energy]") {
    // Walton's rigid impulse model: the contact slides throughout when the slip speed u0 exceeds
    // 7/2 mu J/m, J = (1 + e_n) m v_n the normal impulse. Normal: impact (1 - e_c^2) m v_n^2 / 2
    // (the head-on case above). Tangential, separately: the slip speed falls as
    // u = u0 - 7/2 mu J_n(t)/m, so the friction work is mu int u dJ_n = mu J (u0 - 7/4 mu J/m).
    // With the engine's own normal impulse it is the booked abrasion to round-off; with the
    // closed-form e_c it is within 1.1 % at the case default dt, at first order.
    const Real e = 0.5, mu = 0.2, vn = 1.0, u0 = 3.0;
    const Normal nm(e);
    const auto friction = [&](Real en) {
        const Real J = (1 + en) * m * vn;
        return mu * J * (u0 - 1.75 * mu * J / m);
    };
    REQUIRE(u0 > 3.5 * mu * (1 + nm.e_c) * vn);
    Real err[3];
    int k = 0;
    for (const Real f : {0.1, 0.05, 0.025}) {
        OneBall b(e, mu, f, Vec3::UnitY(), Vec3::Zero(), ball(Vec3(0, r, 0), Vec3(u0, -vn, 0)));
        b.eng.run(static_cast<std::int64_t>(std::ceil(2e-3 / b.eng.dt())));
        const sim::EnergyState e1 = b.eng.energy();
        Vec3 x, v, w;
        b.state(x, v, w);
        const Real en = v.y() / vn; // the engine's normal restitution
        const Real lost_t =
            0.5 * m * u0 * u0 - 0.5 * m * v.x() * v.x() - 0.5 * 0.4 * m * r * r * w.z() * w.z();
        err[k] = e1.abrasion / friction(nm.e_c) - 1;
        INFO("dt_fraction " << f << ": abrasion " << e1.abrasion << " J, closed form "
                            << friction(nm.e_c) << " J (" << friction(en)
                            << " J with the engine's restitution " << en << ")");
        CHECK(e1.abrasion == Approx(friction(en)).epsilon(1e-9));
        CHECK(e1.abrasion == Approx(lost_t).epsilon(1e-9)); // all the tangential loss
        CHECK(std::abs(err[k]) < 0.015);
        // the tangential impulse is mu J: the slip speed lost is 7/2 mu J / m
        CHECK(u0 - slip(v, w) == Approx(3.5 * mu * (1 + en) * vn).epsilon(1e-9));
        CHECK(e1.impact == Approx((1 - nm.e_c * nm.e_c) * 0.5 * m * vn * vn).epsilon(0.05));
        ++k;
    }
    CHECK(std::abs(err[2]) < 0.4 * std::abs(err[0]));
}

TEST_CASE("oblique impact that sticks: abrasion is the dashpot's work, the spring's energy at "
          "unloading is no abrasion",
          "[engine][energy]") {
    // mu large: the contact sticks while the normal force lasts, t < t* (the clamp time of the
    // normal oscillator). The slip u then obeys m_t u' = -k_t xi - C_t u with m_t = 2 m / 7
    // (solid sphere) and xi' = u: a damped oscillator (the linear-spring solution of the
    // sticking regime). The tangential element dissipates the dashpot's int_0^t* C_t u^2 dt,
    // booked as abrasion; at t* the force is 0 and the spring's energy k_t xi(t*)^2 / 2 is lost
    // without friction work: docs/physics.md §4's abrasion does not count it, and the balance shows
    // it as its residual. Tangential energy lost = dashpot + spring, closed form.
    const Real e = 0.5, mu = 100, vn = 1.0, u0 = 0.1;
    const Normal nm(e);
    const Real m_t = 2 * m / 7, k_t = 3.0e5;
    const Real c_t = 0.75 * 2 * nm.zeta * std::sqrt(m * 4.0e5);
    const Real zt = c_t / (2 * std::sqrt(k_t * m_t)), wt = std::sqrt(k_t / m_t);
    const Real st = std::sqrt(1 - zt * zt);
    REQUIRE(zt < 1);
    const auto xi = [&](Real t) {
        return u0 / (wt * st) * std::exp(-zt * wt * t) * std::sin(wt * st * t);
    };
    const auto u = [&](Real t) {
        return u0 * std::exp(-zt * wt * t) *
               (std::cos(wt * st * t) - zt / st * std::sin(wt * st * t));
    };
    const Real dashpot = simpson([&](Real t) { return c_t * u(t) * u(t); }, 0, nm.t_star, 20000);
    const Real spring = 0.5 * k_t * xi(nm.t_star) * xi(nm.t_star);
    const Real lost_closed = 0.5 * m_t * (u0 * u0 - u(nm.t_star) * u(nm.t_star));
    REQUIRE(dashpot + spring == Approx(lost_closed).epsilon(1e-9)); // the oscillator's balance
    const Real tolerance[3] = {0.1, 0.03, 0.01};                    // of the spring's energy
    int k = 0;
    for (const Real f : {0.1, 0.05, 0.025}) {
        OneBall b(e, mu, f, Vec3::UnitY(), Vec3::Zero(), ball(Vec3(0, r, 0), Vec3(u0, -vn, 0)));
        b.eng.run(static_cast<std::int64_t>(std::ceil(2e-3 / b.eng.dt())));
        const sim::EnergyState e1 = b.eng.energy();
        Vec3 x, v, w;
        b.state(x, v, w);
        const Real lost_t =
            0.5 * m * u0 * u0 - 0.5 * m * v.x() * v.x() - 0.5 * 0.4 * m * r * r * w.z() * w.z();
        INFO("dt_fraction " << f << ": abrasion " << e1.abrasion << " J (dashpot " << dashpot
                            << " J), tangential loss less abrasion " << lost_t - e1.abrasion
                            << " J (spring at t* " << spring << " J), tangential loss " << lost_t
                            << " J (" << lost_closed << " J)");
        CHECK(v.y() > 0);
        CHECK(e1.abrasion == Approx(dashpot).epsilon(1e-2)); // measured 0.47 % at f = 0.1
        CHECK(lost_t == Approx(lost_closed).epsilon(1e-2));
        CHECK(lost_t - e1.abrasion == Approx(spring).epsilon(tolerance[k]));
        CHECK(e1.impact == Approx((1 - nm.e_c * nm.e_c) * 0.5 * m * vn * vn).epsilon(0.05));
        ++k;
    }
}

TEST_CASE("a rolling ball's contact stores its tangential spring's energy, and the residual "
          "shrinks at first order with dt",
          "[engine][energy]") {
    // A ball rolls down a 20 degree incline without slip from rest at its equilibrium overlap:
    // the contact holds the friction force F_t = 2/7 m g sin(theta) in its tangential spring,
    // whose energy F_t^2 / (2 k_t) is part of the stored energy (taken from the spring's state).
    // Nothing is dissipated, and the balance's residual is first order in dt and 2e-8 of the
    // energy the ball gains. The books that took the spring's work as the leftover of each step
    // (-F_t . v_t,end dt, with the contact's own kick in v_t,end, which gravity cancels here)
    // had -2.0e-8 J there at the case default dt, 5e-5 of it, first order too.
    const Real g = 9.81, th = 20 * pi / 180;
    const Vec3 n(-std::sin(th), std::cos(th), 0);
    const Real f_t = 2.0 / 7.0 * m * g * std::sin(th);
    Real residual[3] = {0, 0, 0};
    int k = 0;
    for (const Real f : {0.1, 0.05, 0.025}) {
        OneBall b(0.5, 0.5, f, n, Vec3(0, -g, 0),
                  ball((r - m * g * std::cos(th) / 4.0e5) * n, Vec3::Zero()));
        const sim::EnergyState e0 = b.eng.energy();
        b.eng.run(static_cast<std::int64_t>(std::ceil(0.15 / b.eng.dt())));
        const sim::EnergyState e1 = b.eng.energy();
        const Real gained = e0.potential - e1.potential;
        residual[k] = sim::energy_balance_residual(e0, e1);
        INFO("dt_fraction " << f << ": stored tangential " << e1.stored_tangential
                            << " J (F_t^2/2k_t " << f_t * f_t / (2 * 3.0e5) << "), residual "
                            << residual[k] << " J of " << gained << " J, quadrature "
                            << e1.quadrature << " J");
        CHECK(e1.stored_tangential == Approx(f_t * f_t / (2 * 3.0e5)).epsilon(1e-3));
        CHECK(e1.impact + e1.abrasion < 1e-7 * gained);
        CHECK(e1.quadrature <= 0);
        CHECK(std::abs(residual[k]) < 1e-7 * gained);
        ++k;
    }
    for (int q = 0; q < 2; ++q) {
        CHECK(std::abs(residual[q + 1]) < 0.6 * std::abs(residual[q]));
        CHECK(std::abs(residual[q + 1]) > 0.4 * std::abs(residual[q]));
    }
}

TEST_CASE("a ball dropped on a plane: the balance's residual shrinks at least at first order",
          "[engine][energy]") {
    // Dropped from 2 mm, e = 0.5: it bounces and comes to rest. The laws' quadrature does not
    // see gravity's share of the kick while in contact; the residual is 0.8 % of the impact
    // energy at the case default dt and shrinks with dt (measured 3.3 and 4.8 per halving).
    const Real g = 9.81;
    Real residual[3];
    int k = 0;
    for (const Real f : {0.1, 0.05, 0.025}) {
        OneBall b(0.5, 0.5, f, Vec3::UnitY(), Vec3(0, -g, 0),
                  ball(Vec3(0, r + 2e-3, 0), Vec3::Zero()));
        const sim::EnergyState e0 = b.eng.energy();
        b.eng.run(static_cast<std::int64_t>(std::ceil(0.15 / b.eng.dt())));
        const sim::EnergyState e1 = b.eng.energy();
        residual[k] = sim::energy_balance_residual(e0, e1);
        INFO("dt_fraction " << f << ": residual " << residual[k] << " J, impact " << e1.impact
                            << " J, potential lost " << e0.potential - e1.potential << " J");
        CHECK(e1.impact == Approx(e0.potential - e1.potential).epsilon(0.02));
        CHECK(std::abs(residual[k]) < 0.01 * e1.impact);
        ++k;
    }
    CHECK(std::abs(residual[1]) < 0.6 * std::abs(residual[0]));
    CHECK(std::abs(residual[2]) < 0.6 * std::abs(residual[1]));
}
