#include "millwear/integrate/verlet.hpp"

#include <cstddef>

namespace mw::integrate {
namespace {

/// v += h (F/m + g); omega += h T/I on raw interleaved arrays (one pass, vectorisable).
void kick(ParticleStore& p, Real h, const Vec3& g) {
    Real* v = p.velocity.storage().data();
    Real* w = p.omega.storage().data();
    const Real* f = p.force.storage().data();
    const Real* t = p.torque.storage().data();
    const Real* m = p.mass.data();
    const Real* ii = p.inv_inertia.data();
    const Real gx = g.x(), gy = g.y(), gz = g.z();
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        const Real hm = h / m[i], hi = h * ii[i];
        v[3 * i + 0] += hm * f[3 * i + 0] + h * gx;
        v[3 * i + 1] += hm * f[3 * i + 1] + h * gy;
        v[3 * i + 2] += hm * f[3 * i + 2] + h * gz;
        w[3 * i + 0] += hi * t[3 * i + 0];
        w[3 * i + 1] += hi * t[3 * i + 1];
        w[3 * i + 2] += hi * t[3 * i + 2];
    }
}

} // namespace

void first_half(ParticleStore& p, Real dt, const Vec3& gravity) {
    kick(p, dt / 2, gravity);
    Real* x = p.position.storage().data();
    const Real* v = p.velocity.storage().data();
    for (std::size_t k = 0; k < 3 * p.n_owned; ++k) x[k] += dt * v[k];
}

void second_half(ParticleStore& p, Real dt, const Vec3& gravity) {
    kick(p, dt / 2, gravity);
}

Real kinetic_energy(const ParticleStore& p) {
    Real e = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i)
        e += p.mass[i] * p.velocity[i].squaredNorm() + p.omega[i].squaredNorm() / p.inv_inertia[i];
    return e / 2;
}

Real potential_energy(const ParticleStore& p, const Vec3& gravity) {
    Real e = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i) e -= p.mass[i] * gravity.dot(p.position[i]);
    return e;
}

} // namespace mw::integrate
