// Velocity Verlet: exact for constant forces, second order for a harmonic oscillator, owned
// particles only, and the kinetic/potential energy sums.
#include "millwear/integrate/verlet.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <vector>

using namespace mw;

namespace {

/// Appends a ball of mass m (to rounding: a material of its own, of mass m / r^3 per r^3).
std::size_t push_ball(ParticleStore& p, GlobalId id, Real r, Real m, const Vec3& x, const Vec3& v,
                      const Vec3& w) {
    const auto mat = static_cast<TypeId>(p.mass_per_r3.size());
    p.mass_per_r3.push_back(m / (r * r * r));
    return push_particle(p, id, mat, r, x, v, w);
}

ParticleStore one_ball(const Vec3& x, const Vec3& v, const Vec3& w, Real m = 2.0, Real r = 0.1) {
    ParticleStore p;
    push_ball(p, 0, r, m, x, v, w);
    p.n_owned = 1;
    return p;
}

/// x(T) of a unit-mass oscillator (k = 1) started at x = 1, v = 0, after one period 2 pi.
Real oscillator_error(int steps) {
    ParticleStore p = one_ball(Vec3(1, 0, 0), Vec3::Zero(), Vec3::Zero(), 1.0);
    const Real dt = 2 * pi / steps;
    p.force[0] = -p.position[0];
    for (int k = 0; k < steps; ++k) {
        integrate::first_half(p, dt, Vec3::Zero());
        p.force[0] = -p.position[0];
        integrate::second_half(p, dt, Vec3::Zero());
    }
    return (p.position[0] - Vec3(1, 0, 0)).norm() + p.velocity[0].norm();
}

} // namespace

TEST_CASE("free flight under gravity is exact", "[integrate]") {
    const Vec3 g(0, -9.81, 0), x0(0.1, 2.0, -0.3), v0(1.5, 3.0, 0.25);
    ParticleStore p = one_ball(x0, v0, Vec3::Zero());
    const Real dt = 1e-3;
    const int n = 1000;
    for (int k = 0; k < n; ++k) {
        integrate::first_half(p, dt, g);
        p.force.matrix().setZero();
        integrate::second_half(p, dt, g);
    }
    const Real t = n * dt;
    CHECK((p.position[0] - (x0 + v0 * t + 0.5 * g * t * t)).norm() < 1e-12);
    CHECK((p.velocity[0] - (v0 + g * t)).norm() < 1e-12);
    // total mechanical energy is conserved exactly up to round-off
    const Real e0 = 0.5 * 2.0 * v0.squaredNorm() - 2.0 * g.dot(x0);
    CHECK(integrate::kinetic_energy(p) + integrate::potential_energy(p, g) ==
          Approx(e0).epsilon(1e-12));
}

TEST_CASE("constant force and torque: v = v0 + F t / m, omega = omega0 + T t / I", "[integrate]") {
    const Real m = 0.5, r = 0.02, inertia = 0.4 * m * r * r;
    ParticleStore p = one_ball(Vec3::Zero(), Vec3::Zero(), Vec3(1, 2, 3), m, r);
    const Vec3 f(0.3, -0.2, 0.1), tq(1e-4, 0, -2e-4);
    const Real dt = 1e-4;
    for (int k = 0; k < 500; ++k) {
        integrate::first_half(p, dt, Vec3::Zero());
        p.force[0] = f;
        p.torque[0] = tq;
        integrate::second_half(p, dt, Vec3::Zero());
    }
    // the first half of the first step had no force yet: half a kick is missing
    const Real t = 500 * dt - dt / 2;
    CHECK((p.velocity[0] - f / m * t).norm() < 1e-12);
    CHECK((p.omega[0] - (Vec3(1, 2, 3) + tq / inertia * t)).norm() < 1e-9);
}

TEST_CASE("harmonic oscillator: second order, bounded energy error", "[integrate]") {
    const Real e1 = oscillator_error(200), e2 = oscillator_error(400);
    CHECK(e1 < 1e-3);
    CHECK(e1 / e2 == Approx(4.0).epsilon(0.05));
}

TEST_CASE("only owned particles move; energies count owned only", "[integrate]") {
    ParticleStore p;
    push_ball(p, 0, 0.1, 2.0, Vec3(0, 1, 0), Vec3(1, 0, 0), Vec3(0, 0, 10));
    push_ball(p, 1, 0.1, 3.0, Vec3(5, 5, 5), Vec3(7, 7, 7), Vec3(1, 1, 1));
    p.n_owned = 1; // particle 1 is a ghost
    p.force[1] = Vec3(100, 100, 100);
    const Vec3 g(0, -9.81, 0);
    // KE = m v^2/2 + I w^2/2 = 1 + (0.4 * 2 * 0.01) * 100 / 2 = 1.4 J; PE = -m g.x = 19.62 J
    CHECK(integrate::kinetic_energy(p) == Approx(1.4));
    CHECK(integrate::potential_energy(p, g) == Approx(19.62));
    integrate::first_half(p, 0.01, g);
    integrate::second_half(p, 0.01, g);
    CHECK(p.position[1] == Vec3(5, 5, 5));
    CHECK(p.velocity[1] == Vec3(7, 7, 7));
    CHECK(p.omega[1] == Vec3(1, 1, 1));
    CHECK(p.position[0].x() == Approx(0.01));
    CHECK(p.velocity[0].y() == Approx(-9.81 * 0.01));
}

TEST_CASE("first_half_step: bitwise first_half, owned force/torque zeroed, half-skin test",
          "[integrate]") {
    // three owned balls with forces and torques, one ghost
    ParticleStore a;
    for (int k = 0; k < 3; ++k)
        push_ball(a, k, 0.01 + 0.002 * k, 0.3 + 0.1 * k, Vec3(0.1 * k, -0.2, 0.05 * k),
                  Vec3(0.7, -1.3 + k, 0.2), Vec3(3.0, -k, 11.0));
    push_ball(a, 3, 0.01, 0.4, Vec3(1, 1, 1), Vec3(2, 2, 2), Vec3(4, 4, 4));
    a.n_owned = 3;
    for (std::size_t k = 0; k < 4; ++k) {
        a.force[k] = Vec3(0.3 * k - 1.1, 2.7, -0.01 * k);
        a.torque[k] = Vec3(1e-4 * k, -3e-5, 7e-6);
    }
    const Vec3 g(0, -9.81, 0);
    const Real dt = 1.7e-4;
    std::vector<Real> ref(a.position.storage().begin(),
                          a.position.storage().begin() + 3 * static_cast<std::ptrdiff_t>(3));
    ParticleStore b = a;
    integrate::first_half(a, dt, g);
    // ball 1 moves by |v| dt; a limit just below and just above its squared displacement
    Real moved2 = 0;
    for (int d = 0; d < 3; ++d) {
        const Real dx = a.position[1][d] - ref[3 + static_cast<std::size_t>(d)];
        moved2 += dx * dx;
    }
    Real biggest = 0;
    for (std::size_t k = 0; k < 3; ++k) {
        Real m2 = 0;
        for (int d = 0; d < 3; ++d) {
            const Real dx = a.position[k][d] - ref[3 * k + static_cast<std::size_t>(d)];
            m2 += dx * dx;
        }
        biggest = std::max(biggest, m2);
    }
    REQUIRE(biggest > 0);
    {
        ParticleStore c = b;
        CHECK(integrate::first_half_step(c, dt, g, ref, std::nextafter(biggest, 0.0)));
        ParticleStore e = b;
        CHECK_FALSE(integrate::first_half_step(e, dt, g, ref, biggest)); // strictly greater
        CHECK(moved2 <= biggest);
    }
    const bool moved = integrate::first_half_step(b, dt, g, ref, 1.0);
    CHECK_FALSE(moved);
    for (std::size_t k = 0; k < 4; ++k) {
        for (int d = 0; d < 3; ++d) { // bitwise
            CHECK(b.position[k][d] == a.position[k][d]);
            CHECK(b.velocity[k][d] == a.velocity[k][d]);
            CHECK(b.omega[k][d] == a.omega[k][d]);
        }
        if (k < 3) {
            CHECK(b.force[k] == Vec3::Zero());
            CHECK(b.torque[k] == Vec3::Zero());
        } else { // the ghost keeps its force and state
            CHECK(b.force[k] == a.force[k]);
            CHECK(b.torque[k] == a.torque[k]);
        }
    }
    // no reference for this owned count: "moved", as after a migration
    ParticleStore c = a;
    CHECK(integrate::first_half_step(c, dt, g, std::span<const Real>(ref.data(), 6), 1.0));
    ParticleStore empty;
    CHECK_FALSE(integrate::first_half_step(empty, dt, g, {}, 1.0));
}

TEST_CASE("a kick table gives bitwise the kicks of the per-ball masses", "[integrate]") {
    // two classes of two materials and radii, interleaved, an odd count (the SSE2 pairs and the
    // scalar tail), one ghost
    ParticleStore a;
    a.mass_per_r3 = {mass_per_r3_of(7800), mass_per_r3_of(2500)};
    const Real radius[2] = {0.025, 0.0125};
    std::vector<std::uint8_t> cls;
    for (int k = 0; k < 7; ++k) {
        const int c = (k * 5 + 1) % 3 == 0 ? 1 : 0;
        push_particle(a, k, static_cast<TypeId>(c), radius[c], Vec3(0.1 * k, -0.2, 0.05 * k),
                      Vec3(0.7, -1.3 + k, 0.2), Vec3(3.0, -k, 11.0));
        cls.push_back(static_cast<std::uint8_t>(c));
    }
    a.n_owned = 6;
    for (std::size_t k = 0; k < a.size(); ++k) {
        a.force[k] = Vec3(0.3 * static_cast<Real>(k) - 1.1, 2.7, -0.01);
        a.torque[k] = Vec3(1e-4, -3e-5 * static_cast<Real>(k), 7e-6);
    }
    const Real dt = 1.3e-4;
    std::vector<Real> hm(2), hi(2);
    for (int c = 0; c < 2; ++c) {
        const Real m =
            a.mass_per_r3[static_cast<std::size_t>(c)] * radius[c] * radius[c] * radius[c];
        hm[static_cast<std::size_t>(c)] = (dt / 2) / m;
        hi[static_cast<std::size_t>(c)] = (dt / 2) * inverse_inertia(m, radius[c]);
    }
    const integrate::KickTable table{cls.data(), hm.data(), hi.data()};
    ParticleStore b = a;
    const Vec3 g(0, -9.81, 0);
    const std::vector<Real> ref(3 * a.n_owned, 0.0);
    const bool ma = integrate::first_half_step(a, dt, g, ref, 1e-12);
    const bool mb = integrate::first_half_step(b, dt, g, ref, 1e-12, table);
    CHECK(ma == mb);
    for (std::size_t k = 0; k < a.size(); ++k) {
        a.force[k] = b.force[k] = Vec3(-0.2, 0.1 * static_cast<Real>(k), 0.4);
        a.torque[k] = b.torque[k] = Vec3(2e-5, 1e-5, -3e-5 * static_cast<Real>(k));
    }
    integrate::second_half(a, dt, g);
    integrate::second_half(b, dt, g, table);
    CHECK(a.position.storage() == b.position.storage());
    CHECK(a.velocity.storage() == b.velocity.storage());
    CHECK(a.omega.storage() == b.omega.storage());
    // the table is what the kick reads: another table gives other velocities
    std::vector<Real> hm2 = hm;
    hm2[1] *= 2;
    integrate::second_half(b, dt, g, {cls.data(), hm2.data(), hi.data()});
    integrate::second_half(a, dt, g, table);
    CHECK(a.velocity.storage() != b.velocity.storage());
}
