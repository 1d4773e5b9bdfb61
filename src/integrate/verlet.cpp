#include "millwear/integrate/verlet.hpp"

#include <algorithm>
#include <cstddef>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace mw::integrate {
namespace {

/// The raw interleaved arrays of the owned particles a step reads and writes.
struct Arrays {
    Real* x;
    Real* v;
    Real* w;
    Real* f;
    Real* t;
    const TypeId* mat;
    const Real* c; ///< mass per r^3 of each material: m = c r r r (mass_of())
    const Real* r;
    std::size_t n;
    KickTable tab;
    explicit Arrays(ParticleStore& p, const KickTable& table = {})
        : x(p.position.storage().data())
        , v(p.velocity.storage().data())
        , w(p.omega.storage().data())
        , f(p.force.storage().data())
        , t(p.torque.storage().data())
        , mat(p.material.data())
        , c(p.mass_per_r3.data())
        , r(p.radius.data())
        , n(p.n_owned)
        , tab(table) {}
};

/// Ball i: v += h/m F + h g; omega += (h I^-1) T, in this order of operations (the reference
/// arithmetic: every path below gives bitwise these values; I^-1 as inverse_inertia()).
/// Table: the factors from a.tab (the same values).
template <bool Table>
inline void kick_one(const Arrays& a, std::size_t i, Real h, Real hgx, Real hgy, Real hgz) {
    Real hm, hi;
    if constexpr (Table) {
        hm = a.tab.hm[a.tab.cls[i]];
        hi = a.tab.hi[a.tab.cls[i]];
    } else {
        const KickFactors k = kick_factors(h, ball_mass_per_r3(a.c[a.mat[i]], a.r[i]), a.r[i]);
        hm = k.hm;
        hi = k.hi;
    }
    a.v[3 * i + 0] += hm * a.f[3 * i + 0] + hgx;
    a.v[3 * i + 1] += hm * a.f[3 * i + 1] + hgy;
    a.v[3 * i + 2] += hm * a.f[3 * i + 2] + hgz;
    a.w[3 * i + 0] += hi * a.t[3 * i + 0];
    a.w[3 * i + 1] += hi * a.t[3 * i + 1];
    a.w[3 * i + 2] += hi * a.t[3 * i + 2];
}

#if defined(__SSE2__)
/// kick_one() for balls i and i + 1 with SSE2 (their 6 interleaved components are three
/// 2-lane vectors; IEEE-754 lane arithmetic, the same operations: bitwise kick_one()).
template <bool Table> struct Kick2 {
    __m128d h, g01, g23, g45, one, c04;
    Kick2(Real hh, Real hgx, Real hgy, Real hgz)
        : h(_mm_set1_pd(hh))
        , g01(_mm_set_pd(hgy, hgx))
        , g23(_mm_set_pd(hgx, hgz))
        , g45(_mm_set_pd(hgz, hgy))
        , one(_mm_set1_pd(1.0))
        , c04(_mm_set1_pd(0.4)) {}
    inline void operator()(const Arrays& a, std::size_t i) const {
        __m128d hm, hi;
        if constexpr (Table) {
            const std::uint8_t c0 = a.tab.cls[i], c1 = a.tab.cls[i + 1];
            hm = _mm_set_pd(a.tab.hm[c1], a.tab.hm[c0]);
            hi = _mm_set_pd(a.tab.hi[c1], a.tab.hi[c0]);
        } else {
            const __m128d r = _mm_loadu_pd(a.r + i);
            const __m128d m = _mm_mul_pd(
                _mm_mul_pd(_mm_mul_pd(_mm_set_pd(a.c[a.mat[i + 1]], a.c[a.mat[i]]), r), r), r);
            hm = _mm_div_pd(h, m);
            const __m128d ii = _mm_div_pd(one, _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(c04, m), r), r));
            hi = _mm_mul_pd(h, ii);
        }
        const __m128d m0 = _mm_unpacklo_pd(hm, hm), m2 = _mm_unpackhi_pd(hm, hm);
        const __m128d i0 = _mm_unpacklo_pd(hi, hi), i2 = _mm_unpackhi_pd(hi, hi);
        Real* v = a.v + 3 * i;
        Real* w = a.w + 3 * i;
        const Real* f = a.f + 3 * i;
        const Real* t = a.t + 3 * i;
        const __m128d v0 =
            _mm_add_pd(_mm_loadu_pd(v), _mm_add_pd(_mm_mul_pd(m0, _mm_loadu_pd(f)), g01));
        const __m128d v1 =
            _mm_add_pd(_mm_loadu_pd(v + 2), _mm_add_pd(_mm_mul_pd(hm, _mm_loadu_pd(f + 2)), g23));
        const __m128d v2 =
            _mm_add_pd(_mm_loadu_pd(v + 4), _mm_add_pd(_mm_mul_pd(m2, _mm_loadu_pd(f + 4)), g45));
        _mm_storeu_pd(v, v0);
        _mm_storeu_pd(v + 2, v1);
        _mm_storeu_pd(v + 4, v2);
        _mm_storeu_pd(w, _mm_add_pd(_mm_loadu_pd(w), _mm_mul_pd(i0, _mm_loadu_pd(t))));
        _mm_storeu_pd(w + 2, _mm_add_pd(_mm_loadu_pd(w + 2), _mm_mul_pd(hi, _mm_loadu_pd(t + 2))));
        _mm_storeu_pd(w + 4, _mm_add_pd(_mm_loadu_pd(w + 4), _mm_mul_pd(i2, _mm_loadu_pd(t + 4))));
    }
};
#endif

/// v += h (F/m + g); omega += h T/I on the owned particles (one pass).
template <bool Table> void kick(const Arrays& a, Real h, const Vec3& g) {
    const Real hgx = h * g.x(), hgy = h * g.y(), hgz = h * g.z();
    std::size_t i = 0;
#if defined(__SSE2__)
    const Kick2<Table> kick2(h, hgx, hgy, hgz);
    for (; i + 2 <= a.n; i += 2) kick2(a, i);
#endif
    for (; i < a.n; ++i) kick_one<Table>(a, i, h, hgx, hgy, hgz);
}

void kick(ParticleStore& p, Real h, const Vec3& g, const KickTable& t) {
    const Arrays a(p, t);
    if (t.cls != nullptr)
        kick<true>(a, h, g);
    else
        kick<false>(a, h, g);
}

/// first_half_step() with or without a kick table.
template <bool Table>
bool first_half_step(const Arrays& a, Real dt, const Vec3& gravity, std::span<const Real> ref,
                     Real limit2) {
    const Real h = dt / 2;
    const Real hgx = h * gravity.x(), hgy = h * gravity.y(), hgz = h * gravity.z();
    const bool test = ref.size() == 3 * a.n;
    const Real* r = test ? ref.data() : a.x; // without a reference, moved is 1 already
    int moved = test ? 0 : 1;
    // Ball i after its kick: drift, displacement test, force and torque zeroed once read.
    const auto rest = [&](std::size_t i) {
        Real* x = a.x + 3 * i;
        const Real* v = a.v + 3 * i;
        const Real* ri = r + 3 * i;
        const Real px = x[0] + dt * v[0], py = x[1] + dt * v[1], pz = x[2] + dt * v[2];
        x[0] = px;
        x[1] = py;
        x[2] = pz;
        const Real dx = px - ri[0], dy = py - ri[1], dz = pz - ri[2];
        moved |= dx * dx + dy * dy + dz * dz > limit2 ? 1 : 0;
        std::fill_n(a.f + 3 * i, 3, 0.0);
        std::fill_n(a.t + 3 * i, 3, 0.0);
    };
    std::size_t i = 0;
#if defined(__SSE2__)
    const Kick2<Table> kick2(h, hgx, hgy, hgz);
    for (; i + 2 <= a.n; i += 2) {
        kick2(a, i);
        rest(i);
        rest(i + 1);
    }
#endif
    for (; i < a.n; ++i) {
        kick_one<Table>(a, i, h, hgx, hgy, hgz);
        rest(i);
    }
    return moved != 0;
}

} // namespace

void first_half(ParticleStore& p, Real dt, const Vec3& gravity) {
    kick(p, dt / 2, gravity, {});
    Real* x = p.position.storage().data();
    const Real* v = p.velocity.storage().data();
    for (std::size_t k = 0; k < 3 * p.n_owned; ++k) x[k] += dt * v[k];
}

void second_half(ParticleStore& p, Real dt, const Vec3& gravity, const KickTable& table) {
    kick(p, dt / 2, gravity, table);
}

bool first_half_step(ParticleStore& p, Real dt, const Vec3& gravity, std::span<const Real> ref,
                     Real limit2, const KickTable& table) {
    const Arrays a(p, table);
    return table.cls != nullptr ? first_half_step<true>(a, dt, gravity, ref, limit2)
                                : first_half_step<false>(a, dt, gravity, ref, limit2);
}

Real kinetic_energy(const ParticleStore& p) {
    Real e = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        const Real m = mass_of(p, i);
        e += m * p.velocity[i].squaredNorm() +
             p.omega[i].squaredNorm() / inverse_inertia(m, p.radius[i]);
    }
    return e / 2;
}

Real potential_energy(const ParticleStore& p, const Vec3& gravity) {
    Real e = 0;
    for (std::size_t i = 0; i < p.n_owned; ++i) e -= mass_of(p, i) * gravity.dot(p.position[i]);
    return e;
}

} // namespace mw::integrate
