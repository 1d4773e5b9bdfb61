#pragma once
/// \file
/// Ball-ball contacts evaluated a batch at a time (docs/performance.md §2): the driver gathers up
/// to `batch_size` touching pairs into structure-of-arrays lanes (PairBatch), evaluate_batch()
/// runs the contact law on all lanes in one branch-free loop that the compiler vectorises, and the
/// driver scatters forces, torques, energies and the updated contact state back in pair order.
/// The loop body is the same law code as a single contact (laws.hpp: evaluate(Coef, ...)) and the
/// same geometry as before, with floating-point contraction off in its translation unit: every
/// lane gives bitwise the result of the scalar evaluation, on every instruction set.
#include "millwear/contact/laws.hpp"

#include <cstdint>

namespace mw::contact {

/// The constants of one pair of ball classes (radii r_a, r_b [m], masses m_a, m_b [kg],
/// materials): the law's Coef with R* = r_a r_b / (r_a + r_b), m* = m_a m_b / (m_a + m_b)
/// (frame.hpp), and the pair's contact distance.
template <class Law> struct BallPairCoef {
    typename Law::Coef law;
    Real r_a = 0, r_b = 0; ///< radii [m]
    Real rsum2 = 0;        ///< (r_a + r_b)^2 [m^2]
    Real rsum = 0;         ///< [m]
    Real inv_rmin = 0;     ///< 1 / min(r_a, r_b) [1/m]
};

template <class Law>
[[gnu::always_inline]] inline BallPairCoef<Law>
ball_pair_coef(const Law& law, const typename Law::Params& params, Real r_a, Real r_b, Real m_a,
               Real m_b, Real dt) noexcept {
    BallPairCoef<Law> c;
    c.rsum = r_a + r_b;
    c.rsum2 = c.rsum * c.rsum;
    c.r_a = r_a;
    c.r_b = r_b;
    c.inv_rmin = 1 / std::min(r_a, r_b);
    c.law = law.coef(params, r_a * r_b / c.rsum, m_a * m_b / (m_a + m_b), dt);
    return c;
}

/// Lanes per batch: 64 keeps a PairBatch (about 19 KB) in the L1 cache.
inline constexpr int batch_size = 64;

/// The contact states of a batch's lanes (ContactState, one array per field).
struct StateLanes {
    Real xi[3][batch_size], impact[batch_size];

    /// The contact state of lane i, in and out.
    [[gnu::always_inline]] ContactState get(int i) const noexcept {
        ContactState st;
        st.spring[0] = xi[0][i];
        st.spring[1] = xi[1][i];
        st.spring[2] = xi[2][i];
        st.impact = impact[i];
        return st;
    }
    [[gnu::always_inline]] void set(int i, const ContactState& st) noexcept {
        xi[0][i] = st.spring[0];
        xi[1][i] = st.spring[1];
        xi[2][i] = st.spring[2];
        impact[i] = st.impact;
    }
};

/// One batch of touching ball pairs (a, b) in structure-of-arrays form. Inputs: the centre
/// distance vector d = x_b - x_a [m] and |d|^2, the velocities [m/s] and angular velocities
/// [rad/s] of both balls, the contact state and the index of the pair's BallPairCoef. Outputs: the
/// force on a (b receives its negative) [N], the torques on a and b [N m], the energies of this
/// step [J], overlap / min radius, and 1 where the Coulomb cap was active (ContactResult::sliding),
/// else 0 (a Real, as wide as the other lanes: the loop stays one vector width).
struct alignas(64) PairBatch {
    Real dx[batch_size], dy[batch_size], dz[batch_size], d2[batch_size];
    Real va[3][batch_size], wa[3][batch_size], vb[3][batch_size], wb[3][batch_size];
    StateLanes st;
    std::int32_t coef[batch_size];
    Real f[3][batch_size], ta[3][batch_size], tb[3][batch_size];
    Real d_impact[batch_size], d_abrasion[batch_size], d_quadrature[batch_size], ratio[batch_size];
    Real sliding[batch_size];

    [[gnu::always_inline]] ContactState state(int i) const noexcept { return st.get(i); }
    [[gnu::always_inline]] void set_state(int i, const ContactState& s) noexcept { st.set(i, s); }
};

/// One batch of ball-wall contacts in structure-of-arrays form. Inputs: the unit normal from the
/// ball's centre toward the wall, the overlap [m], the contact-point velocity of the wall
/// relative to the ball [m/s], the contact state and the index of the lane's Law::Coef. Outputs:
/// the force on the ball [N], the energies of this step [J] and 1 where the Coulomb cap was
/// active, else 0 (as PairBatch::sliding).
struct alignas(64) WallBatch {
    Real n[3][batch_size], overlap[batch_size], v[3][batch_size];
    StateLanes st;
    std::int32_t coef[batch_size];
    Real f[3][batch_size];
    Real d_impact[batch_size], d_abrasion[batch_size], d_quadrature[batch_size];
    Real sliding[batch_size];

    [[gnu::always_inline]] ContactState state(int i) const noexcept { return st.get(i); }
    [[gnu::always_inline]] void set_state(int i, const ContactState& s) noexcept { st.set(i, s); }
};

/// Lanes [0, m) of `b` (0 < m <= batch_size; |d| < r_a + r_b): the law on each, the state updated
/// in place. The unit normal n = d/|d| points from a to b, the levers are r_a n and -r_b n, and
/// the relative contact-point velocity is (v_b + w_b x lever_b) - (v_a + w_a x lever_a).
/// `Uniform`: every lane has the constants coefs[b.coef[0]] (one pair of ball classes: loaded
/// once, no gathers).
template <bool Uniform, class Law>
[[gnu::always_inline]] inline void evaluate_batch_impl(const Law& law,
                                                       const BallPairCoef<Law>* coefs, PairBatch& b,
                                                       int m, Real dt) noexcept {
    const BallPairCoef<Law> c0 = coefs[b.coef[0]];
    for (int i = 0; i < m; ++i) {
        const BallPairCoef<Law>& c = Uniform ? c0 : coefs[b.coef[i]];
        const Real dist = std::sqrt(b.d2[i]);
        const Vec3 d(b.dx[i], b.dy[i], b.dz[i]);
        const Vec3 nrm = d / dist;
        const Real overlap = c.rsum - dist;
        const Vec3 lever_a = c.r_a * nrm, lever_b = -c.r_b * nrm;
        const Vec3 va = Vec3(b.va[0][i], b.va[1][i], b.va[2][i]) +
                        Vec3(b.wa[0][i], b.wa[1][i], b.wa[2][i]).cross(lever_a);
        const Vec3 vb = Vec3(b.vb[0][i], b.vb[1][i], b.vb[2][i]) +
                        Vec3(b.wb[0][i], b.wb[1][i], b.wb[2][i]).cross(lever_b);
        ContactState st = b.state(i);
        const ContactResult r = law.evaluate(c.law, nrm, overlap, vb - va, st, dt);
        const Vec3 ta = lever_a.cross(r.force), tb = lever_b.cross(Vec3(-r.force));
        for (int q = 0; q < 3; ++q) {
            b.f[q][i] = r.force[q];
            b.ta[q][i] = ta[q];
            b.tb[q][i] = tb[q];
        }
        b.set_state(i, st);
        b.d_impact[i] = r.d_impact;
        b.d_abrasion[i] = r.d_abrasion;
        b.d_quadrature[i] = r.d_quadrature;
        b.ratio[i] = overlap * c.inv_rmin;
        b.sliding[i] = r.sliding ? Real(1) : Real(0);
    }
}

/// Lanes [0, m) of `b` (0 < m <= batch_size, overlap > 0): the law on each with the constants
/// coefs[b.coef[i]], the state updated in place; bitwise law.evaluate(coef, n, overlap, v, ...).
/// `Uniform`: every lane has coefs[b.coef[0]] (loaded once, no gathers).
template <bool Uniform, class Law>
[[gnu::always_inline]] inline void evaluate_wall_batch_impl(const Law& law,
                                                            const typename Law::Coef* coefs,
                                                            WallBatch& b, int m, Real dt) noexcept {
    const typename Law::Coef c0 = coefs[b.coef[0]];
    for (int i = 0; i < m; ++i) {
        const typename Law::Coef& c = Uniform ? c0 : coefs[b.coef[i]];
        const Vec3 nrm(b.n[0][i], b.n[1][i], b.n[2][i]);
        const Vec3 v(b.v[0][i], b.v[1][i], b.v[2][i]);
        ContactState st = b.state(i);
        const ContactResult r = law.evaluate(c, nrm, b.overlap[i], v, st, dt);
        for (int q = 0; q < 3; ++q) b.f[q][i] = r.force[q];
        b.set_state(i, st);
        b.d_impact[i] = r.d_impact;
        b.d_abrasion[i] = r.d_abrasion;
        b.d_quadrature[i] = r.d_quadrature;
        b.sliding[i] = r.sliding ? Real(1) : Real(0);
    }
}

/// evaluate_batch_impl and evaluate_wall_batch_impl for the built laws, compiled once per
/// instruction set (x86-64: AVX-512, AVX2 and the baseline, chosen at load time) in
/// src/contact/batch.cpp. `uniform`: all lanes have the same b.coef.
void evaluate_batch(const LinearLaw& law, const BallPairCoef<LinearLaw>* coefs, PairBatch& b, int m,
                    bool uniform, Real dt) noexcept;
void evaluate_batch(const HertzMindlinLaw& law, const BallPairCoef<HertzMindlinLaw>* coefs,
                    PairBatch& b, int m, bool uniform, Real dt) noexcept;
void evaluate_wall_batch(const LinearLaw& law, const LinearLaw::Coef* coefs, WallBatch& b, int m,
                         bool uniform, Real dt) noexcept;
void evaluate_wall_batch(const HertzMindlinLaw& law, const HertzMindlinLaw::Coef* coefs,
                         WallBatch& b, int m, bool uniform, Real dt) noexcept;

} // namespace mw::contact
