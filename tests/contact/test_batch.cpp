// The batch kernel (contact/batch.hpp) against one-contact-at-a-time evaluation of the same law:
// every lane bitwise equal, for both laws, both tensile modes, sticking and sliding contacts,
// fresh, turning and purely normal histories, uniform and per-lane constants, and partial batches.
// On x86-64 this runs the widest clone the machine has (AVX-512 or AVX2): the clones must give the
// scalar bits.
#include "millwear/contact/batch.hpp"
#include "millwear/contact/table.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

using namespace mw;
using namespace mw::contact;

namespace {

struct Lane {
    Vec3 d, va, wa, vb, wb;
    ContactState st;
    int coef = 0;
};

/// A touching pair with random geometry and kinematics; `kind` picks the history: 0 fresh,
/// 1 tangential (sticking or sliding by its size), 2 along the normal, 3 large (sliding).
Lane random_lane(std::mt19937_64& rng, const BallPairCoef<LinearLaw>& c, int coef) {
    std::uniform_real_distribution<Real> u(-1, 1), ov(1e-6, 0.02);
    Lane l;
    Vec3 n(u(rng), u(rng), u(rng));
    n.normalize();
    const Real overlap = ov(rng) * c.rsum;
    l.d = (c.rsum - overlap) * n;
    l.va = Vec3(u(rng), u(rng), u(rng));
    l.vb = Vec3(u(rng), u(rng), u(rng)) * 0.5;
    l.wa = Vec3(u(rng), u(rng), u(rng)) * 40;
    l.wb = Vec3(u(rng), u(rng), u(rng)) * 40;
    const int kind = static_cast<int>(rng() % 4);
    Vec3 xi = Vec3::Zero();
    if (kind == 1) xi = Vec3(u(rng), u(rng), u(rng)) * 1e-5;
    if (kind == 2) xi = n * 1e-5;
    if (kind == 3) xi = Vec3(u(rng), u(rng), u(rng)) * 1e-2;
    l.st.spring[0] = xi.x();
    l.st.spring[1] = xi.y();
    l.st.spring[2] = xi.z();
    l.st.impact = 1e-3 * std::abs(u(rng));
    l.coef = coef;
    return l;
}

template <class Law> struct Reference {
    Vec3 force, ta, tb;
    ContactState st;
    Real d_impact, d_abrasion, d_quadrature, ratio;
    bool sliding;
};

/// One contact the way a one-pair loop evaluates it.
template <class Law>
Reference<Law> one(const Law& law, const BallPairCoef<Law>& c, const Lane& l, Real dt) {
    Reference<Law> r;
    const Real dist = std::sqrt(l.d.squaredNorm());
    const Vec3 nrm = l.d / dist;
    const Real overlap = c.rsum - dist;
    const Vec3 lever_a = c.r_a * nrm, lever_b = -c.r_b * nrm;
    const Vec3 va = l.va + l.wa.cross(lever_a), vb = l.vb + l.wb.cross(lever_b);
    r.st = l.st;
    const ContactResult res = law.evaluate(c.law, nrm, overlap, vb - va, r.st, dt);
    r.force = res.force;
    r.ta = lever_a.cross(res.force);
    r.tb = lever_b.cross(Vec3(-res.force));
    r.d_impact = res.d_impact;
    r.d_abrasion = res.d_abrasion;
    r.d_quadrature = res.d_quadrature;
    r.ratio = overlap * c.inv_rmin;
    r.sliding = res.sliding;
    return r;
}

template <class Law>
void check_batches(const Law& law, const std::vector<BallPairCoef<Law>>& coefs,
                   const std::vector<BallPairCoef<LinearLaw>>& geometry, Real dt,
                   std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    int lanes = 0, sliding = 0, sticking = 0;
    for (int m : {1, 3, 7, 8, 17, 63, batch_size}) {
        for (const bool uniform : {true, false}) {
            if (!uniform && coefs.size() < 2) continue;
            PairBatch b;
            std::vector<Lane> in;
            for (int i = 0; i < m; ++i) {
                const int ci = uniform ? 1 % static_cast<int>(coefs.size())
                                       : static_cast<int>(rng() % coefs.size());
                const Lane l = random_lane(rng, geometry[static_cast<std::size_t>(ci)], ci);
                in.push_back(l);
                b.dx[i] = l.d.x();
                b.dy[i] = l.d.y();
                b.dz[i] = l.d.z();
                b.d2[i] = l.d.squaredNorm();
                for (int q = 0; q < 3; ++q) {
                    b.va[q][i] = l.va[q];
                    b.wa[q][i] = l.wa[q];
                    b.vb[q][i] = l.vb[q];
                    b.wb[q][i] = l.wb[q];
                    b.st.xi[q][i] = l.st.spring[q];
                }
                b.st.impact[i] = l.st.impact;
                b.coef[i] = l.coef;
            }
            evaluate_batch(law, coefs.data(), b, m, uniform, dt);
            for (int i = 0; i < m; ++i) {
                const auto& l = in[static_cast<std::size_t>(i)];
                const auto r = one(law, coefs[static_cast<std::size_t>(l.coef)], l, dt);
                INFO("m " << m << " lane " << i << " uniform " << uniform);
                for (int q = 0; q < 3; ++q) {
                    REQUIRE(b.f[q][i] == r.force[q]);
                    REQUIRE(b.ta[q][i] == r.ta[q]);
                    REQUIRE(b.tb[q][i] == r.tb[q]);
                    REQUIRE(b.st.xi[q][i] == r.st.spring[q]);
                }
                REQUIRE(b.st.impact[i] == r.st.impact);
                REQUIRE(b.d_impact[i] == r.d_impact);
                REQUIRE(b.d_abrasion[i] == r.d_abrasion);
                REQUIRE(b.d_quadrature[i] == r.d_quadrature);
                REQUIRE(b.ratio[i] == r.ratio);
                REQUIRE(b.sliding[i] == (r.sliding ? 1 : 0));
                sliding += r.sliding ? 1 : 0; // both outcomes of the Coulomb test are covered
                sticking += r.sliding ? 0 : 1;
                ++lanes;
            }
        }
    }
    CHECK(lanes > 100);
    CHECK(sliding > 0);
    CHECK(sticking > 0);
}

std::vector<BallPairCoef<LinearLaw>> geometry_of(Real dt) {
    // three classes of ball: 6.7 mm steel, 12 mm steel, 50 mm steel (radius, mass)
    const Real r[3] = {0.00335, 0.006, 0.025};
    std::vector<BallPairCoef<LinearLaw>> g;
    const LinearLaw law;
    const LinearLaw::Params p{4e5, 3e5, 1, 0.75, 0.3};
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) {
            const Real ma = ball_mass(7800, r[a]);
            const Real mb = ball_mass(7800, r[b]);
            g.push_back(ball_pair_coef(law, p, r[a], r[b], ma, mb, dt));
        }
    return g;
}

template <class Law>
std::vector<BallPairCoef<Law>> coefs_of(const AnyLaw& any, Real dt,
                                        const std::vector<BallPairCoef<LinearLaw>>& g) {
    const auto& lt = std::get<std::pair<Law, PairTable<typename Law::Params>>>(any);
    std::vector<BallPairCoef<Law>> c;
    for (const auto& x : g) {
        const Real ma = ball_mass(7800, x.r_a);
        const Real mb = ball_mass(7800, x.r_b);
        c.push_back(ball_pair_coef(lt.first, lt.second(0, 0), x.r_a, x.r_b, ma, mb, dt));
    }
    return c;
}

LawConfig config(ContactModel model, TensileMode tensile) {
    LawConfig cfg;
    cfg.model = model;
    cfg.tensile = tensile;
    cfg.k_n = 4e5;
    cfg.k_t = 3e5;
    cfg.materials = {{"steel", 7800, 200e9, 0.3}};
    cfg.pairs = {{0.3, 0.5}};
    return cfg;
}

} // namespace

TEST_CASE("batched linear law equals the one-contact law bit for bit", "[contact][batch]") {
    const Real dt = 1e-5;
    const auto g = geometry_of(dt);
    for (const TensileMode t : {TensileMode::clamp, TensileMode::allow}) {
        const AnyLaw any = make_law(config(ContactModel::linear, t));
        const auto& law = std::get<0>(any).first;
        check_batches(law, coefs_of<LinearLaw>(any, dt, g), g, dt, 11 + static_cast<int>(t));
        // one class only
        const auto c = coefs_of<LinearLaw>(any, dt, g);
        check_batches(law, std::vector<BallPairCoef<LinearLaw>>{c[4]},
                      std::vector<BallPairCoef<LinearLaw>>{g[4]}, dt, 5);
    }
}

TEST_CASE("batched Hertz-Mindlin law equals the one-contact law bit for bit", "[contact][batch]") {
    const Real dt = 1e-6;
    const auto g = geometry_of(dt);
    for (const TensileMode t : {TensileMode::clamp, TensileMode::allow}) {
        const AnyLaw any = make_law(config(ContactModel::hertz, t));
        const auto& law = std::get<1>(any).first;
        check_batches(law, coefs_of<HertzMindlinLaw>(any, dt, g), g, dt, 23 + static_cast<int>(t));
    }
}

namespace {

/// Ball-wall lanes against law.evaluate(coef, n, overlap, v, ...) one at a time: random normals,
/// overlaps, velocities and histories (as random_lane), per-lane constants, partial batches.
template <class Law> void check_wall_batches(const Law& law, const AnyLaw& any, Real dt) {
    const auto& lt = std::get<std::pair<Law, PairTable<typename Law::Params>>>(any);
    std::vector<typename Law::Coef> coefs;
    for (const Real r : {0.00335, 0.006, 0.025})
        coefs.push_back(law.coef(lt.second(0, 0), r, ball_mass(7800, r), dt));
    const auto g = geometry_of(dt);
    std::mt19937_64 rng(31);
    int lanes = 0, sliding = 0, sticking = 0;
    for (int m : {1, 5, 8, 33, batch_size}) {
        WallBatch b;
        std::vector<Lane> in;
        std::vector<Vec3> normal;
        std::vector<Real> overlap;
        for (int i = 0; i < m; ++i) {
            const int ci = static_cast<int>(rng() % coefs.size());
            const Lane l = random_lane(rng, g[static_cast<std::size_t>(4 * ci)], ci);
            in.push_back(l);
            normal.push_back(l.d.normalized());
            overlap.push_back(g[static_cast<std::size_t>(4 * ci)].rsum - l.d.norm());
            for (int q = 0; q < 3; ++q) {
                b.n[q][i] = normal.back()[q];
                b.v[q][i] = l.vb[q] - l.va[q];
            }
            b.overlap[i] = overlap.back();
            b.set_state(i, l.st);
            b.coef[i] = ci;
        }
        const bool uniform = m % 2 == 1; // odd m: every lane has the constants of lane 0
        if (uniform)
            for (int i = 1; i < m; ++i) b.coef[i] = b.coef[0];
        evaluate_wall_batch(law, coefs.data(), b, m, uniform, dt);
        for (int i = 0; i < m; ++i) {
            const auto u = static_cast<std::size_t>(i);
            const Lane& l = in[u];
            ContactState st = l.st;
            const ContactResult r = law.evaluate(coefs[static_cast<std::size_t>(b.coef[i])],
                                                 normal[u], overlap[u], l.vb - l.va, st, dt);
            INFO("m " << m << " lane " << i);
            for (int q = 0; q < 3; ++q) {
                REQUIRE(b.f[q][i] == r.force[q]);
                REQUIRE(b.st.xi[q][i] == st.spring[q]);
            }
            REQUIRE(b.st.impact[i] == st.impact);
            REQUIRE(b.d_impact[i] == r.d_impact);
            REQUIRE(b.d_abrasion[i] == r.d_abrasion);
            REQUIRE(b.d_quadrature[i] == r.d_quadrature);
            REQUIRE(b.sliding[i] == (r.sliding ? 1 : 0));
            sliding += r.sliding ? 1 : 0;
            sticking += r.sliding ? 0 : 1;
            ++lanes;
        }
    }
    CHECK(lanes > 100);
    CHECK(sliding > 0);
    CHECK(sticking > 0);
}

} // namespace

TEST_CASE("batched ball-wall contacts equal the one-contact law bit for bit", "[contact][batch]") {
    for (const TensileMode t : {TensileMode::clamp, TensileMode::allow}) {
        const AnyLaw lin = make_law(config(ContactModel::linear, t));
        check_wall_batches(std::get<0>(lin).first, lin, 1e-5);
        const AnyLaw hz = make_law(config(ContactModel::hertz, t));
        check_wall_batches(std::get<1>(hz).first, hz, 1e-6);
    }
}
