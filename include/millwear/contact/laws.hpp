#pragma once
/// \file
/// Contact laws (docs/physics.md §2, §4). A law is a small stateless value type with a nested
/// Params aggregate of per-material-pair constants (precomputed by make_law(), table.hpp), an
/// evaluate() that returns the force together with its exact dissipation split, and
/// stored_energy(). The ContactLaw concept is the whole contract. evaluate() is the hot kernel:
/// inline, noexcept, no allocation, no virtual call; the linear law needs one sqrt (for sqrt(m*))
/// while sticking.
///
/// Sign conventions: n points from i to j, v = v_j^c - v_i^c, v_n = v . n (< 0 approaching),
/// v_t = v - v_n n. The formulas of docs/physics.md (F_n n + F_t* with F_t* = -k_t xi - C_t v_t)
/// are the force on j; the force on i is their negative. See docs/contact.md.
#include "millwear/contact/frame.hpp"
#include "millwear/core/vocabulary.hpp"
#include "millwear/particles/store.hpp"

#include <algorithm>
#include <cmath>
#include <concepts>

namespace mw::contact {

/// The whole contract of a contact law: per-pair Params, a noexcept evaluate() returning force and
/// dissipation split, the stored energies, and the same evaluate() split in two: coef() (what
/// depends only on the two bodies and dt, computed once per pair class) and evaluate(Coef, ...)
/// (per contact and step). Both ways give bitwise the same result.
template <class L>
concept ContactLaw = requires(const L law, const typename L::Params& p, const ContactFrame& c,
                              ContactState& s, const ContactState& cs, Real dt,
                              const typename L::Coef& k) {
    { law.evaluate(p, c, s, dt) }
    noexcept->std::same_as<ContactResult>;
    { law.coef(p, c.r_eff, c.m_eff, dt) }
    noexcept->std::same_as<typename L::Coef>;
    { law.evaluate(k, c.normal, c.overlap, c.v_rel, s, dt) }
    noexcept->std::same_as<ContactResult>;
    { law.stored_energy(p, c, cs) }
    noexcept->std::same_as<Real>;
    { law.normal_energy(p, c) }
    noexcept->std::same_as<Real>;
};

namespace detail {

/// Rotate the tangential history xi onto the tangent plane of the current normal n keeping its
/// length (docs/physics.md §2). |xi|^2 = |xi_p|^2 + (xi.n)^2, so the scale is sqrt(1 + q) with
/// q = (xi.n)^2/|xi_p|^2; for q < 1e-4 the series 1 + q/2 - q^2/8 (error < q^3/16 < 1e-13) saves
/// the sqrt in the usual case of a slowly turning normal. A history purely normal (|xi_p| = 0) has
/// no tangent direction to keep and becomes 0; xi.n = 0 gives q = 0 and xi unchanged.
/// Branch-free (selects, no early return) so that a batch of contacts vectorises (batch.hpp).
[[gnu::always_inline]] inline Vec3 rotate_history(const ContactState& s, const Vec3& n) noexcept {
    const Vec3 xi(s.spring[0], s.spring[1], s.spring[2]);
    const Real xn = xi.dot(n);
    const Vec3 xp = xi - xn * n;
    const Real lp2 = xp.squaredNorm();
    const Real q = xn * xn / lp2; // not used when lp2 = 0
    const Real series = 1 + q * (Real(0.5) - q * Real(0.125));
    const Real scale = q < 1e-4 ? series : std::sqrt(1 + q);
    return (lp2 > 0 ? scale : Real(0)) * xp;
}

/// Time quadrature of the dissipation (docs/contact.md §7). The laws see the half-step velocity
/// v_{n+1/2} of velocity Verlet, while the kick that follows changes the kinetic energy by
/// F . v_{n+1} dt. Booking C v_{n+1/2}^2 dt would be only first-order accurate (18 % too much
/// impact energy at 11 steps per contact, e = 0.2), so the dissipation is booked with the
/// end-of-step velocity this contact's own force produces: v_end = v + F dt / (2 m*) along the
/// normal and v_end = v_t + 7/2 F_t dt / (2 m*) at the contact point (solid spheres, I = 2/5 m r^2,
/// levers r). For an isolated contact the books then close to round-off; other forces on the same
/// particles (several contacts, gravity against a wall, a resting contact whose own kick the
/// others cancel) leave an O(dt) remainder.
///
/// The springs' stored energy is not booked per step: the driver takes it from their states
/// (stored_energy(), normal_energy()). What the quadrature gives a step below 0 is booked as
/// neither impact nor abrasion (energy maps never go negative) but as d_quadrature, the
/// quadrature remainder of the energy balance (docs/contact.md §7).

/// Normal part shared by both laws.
/// F_n = F_el - C_n v_n (repulsive positive). With TensileMode::clamp and F_n < 0 the force is set
/// to 0. Energy really dissipated by the normal element this step: d(KE) = F_n v dt and d(U_el) =
/// -F_el v dt, so D = (F_el - F_n) v dt with v = v_end (above): C_n v_n v_end dt unclamped and F_el
/// v_n dt (> 0, separating) when clamped: the elastic energy released while the force is clamped
/// never returns to the bodies. `kick` = dt / (2 m*) [s/kg]. The quadrature can give a step a small
/// negative value (v_n and v_end of opposite signs at the turning point, or a resting contact
/// jittering about v_n = 0). Energy maps must never go negative, so such a step books 0 impact and
/// its value is `d_quadrature`.
struct NormalPart {
    Real f_n;
    Real d_impact;
    Real d_quadrature;
};
[[gnu::always_inline]] inline NormalPart
normal_part(Real f_el, Real c_n, Real v_n, TensileMode tensile, Real dt, Real kick) noexcept {
    const Real f_raw = f_el - c_n * v_n;
    const Real f = tensile == TensileMode::clamp && f_raw < 0 ? Real(0) : f_raw;
    const Real d = (f_el - f) * (v_n + kick * f) * dt;
    return NormalPart{f, d >= 0 ? d : Real(0), d >= 0 ? Real(0) : d};
}

/// Tangential spring-dashpot-slider (docs/physics.md §2), stiffness k_t [N/m], damping c_t [N s/m],
/// Coulomb cap mu max(F_n, 0). Writes the new history into s.spring; returns the force on j.
/// Dissipation with v_end = v_t + kick_t F_t (kick_t = 7/2 dt / (2 m*)): sliding the friction work
/// -F_t . v_end dt, sticking C_t v_t . v_end dt; a negative sticking value is booked 0 and is
/// `d_quadrature`. A sliding step whose force does work on the bodies (-F_t . v_end < 0: a spring
/// loaded while sticking pushes the slip on) books 0: that energy comes out of the spring, whose
/// energy k_t |xi|^2 / 2 the driver takes from the state, and is no dissipation. The rest of the
/// tangential work went into or came out of the spring.
struct TangentialPart {
    Vec3 f_t_on_j;
    Real d_abrasion;
    bool sliding;
    Real d_quadrature;
};
[[gnu::always_inline]] inline TangentialPart tangential_part(Real k_t, Real c_t, Real cap,
                                                             const Vec3& n, const Vec3& v_t,
                                                             ContactState& s, Real dt,
                                                             Real kick_t) noexcept {
    const Vec3 xi_stick = rotate_history(s, n) + dt * v_t;
    const Vec3 f_stick = -k_t * xi_stick - c_t * v_t;
    const Real f2 = f_stick.squaredNorm();
    // branch-free: both outcomes are computed and the Coulomb test selects (batch.hpp)
    const bool sliding = f2 > cap * cap;
    const Real shrink = cap / std::sqrt(f2); // used only when sliding (f2 > cap^2 >= 0)
    const Vec3 f = (sliding ? shrink : Real(1)) * f_stick;
    const Vec3 xi_slide = -(f + c_t * v_t) / k_t; // consistent reset
    const Vec3 xi(sliding ? xi_slide.x() : xi_stick.x(), sliding ? xi_slide.y() : xi_stick.y(),
                  sliding ? xi_slide.z() : xi_stick.z());
    TangentialPart out{};
    out.sliding = sliding;
    const Vec3 v_end = v_t + kick_t * f;
    const Real work = -f.dot(v_end) * dt; // energy taken from the bodies by F_t this step
    // sticking: the dashpot's quadrature value, clipped at 0 like the normal part
    const Real dashpot = c_t * v_t.dot(v_end) * dt;
    out.d_abrasion = std::max(Real(0), sliding ? work : dashpot);
    out.d_quadrature = sliding ? Real(0) : std::min(Real(0), dashpot);
    out.f_t_on_j = f;
    s.spring[0] = xi.x();
    s.spring[1] = xi.y();
    s.spring[2] = xi.z();
    return out;
}

[[gnu::always_inline]] inline ContactResult
finish(const Vec3& n, const NormalPart& np, const TangentialPart& tp, ContactState& s) noexcept {
    s.impact += np.d_impact;
    return ContactResult{.force = -(np.f_n * n + tp.f_t_on_j),
                         .f_n = np.f_n,
                         .f_t = -tp.f_t_on_j,
                         .d_impact = np.d_impact,
                         .d_abrasion = tp.d_abrasion,
                         .sliding = tp.sliding,
                         .d_quadrature = np.d_quadrature + tp.d_quadrature};
}

} // namespace detail

/// Linear spring-dashpot-slider, Kalala (2008) eqs. (3.4)-(3.7) after Cundall & Strack (1979):
///   F_n  = k_n delta - C_n v_n,  C_n = -2 ln(e) sqrt(m* k_n) / sqrt(ln^2 e + pi^2)   [N]
///   F_t* = -k_t xi - C_t v_t,    C_t = (C_t/C_n) C_n,  |F_t| <= mu F_n              [N]
/// With TensileMode::allow a head-on pair separates with exactly restitution e (damped oscillator).
struct LinearLaw {
    struct Params {
        Real k_n = 0;    ///< normal stiffness [N/m]
        Real k_t = 0;    ///< tangential stiffness [N/m]
        Real damp_n = 0; ///< C_n / sqrt(m*) = -2 ln(e) sqrt(k_n)/sqrt(ln^2 e + pi^2) [sqrt(N/m)]
        Real damp_t = 0; ///< C_t / sqrt(m*) = ratio * damp_n [sqrt(N/m)]
        Real mu = 0;     ///< sliding friction coefficient [-]
    };
    TensileMode tensile = TensileMode::clamp;

    /// What evaluate() needs of one pair of bodies that does not change while they touch:
    /// everything that depends only on their radii, masses, materials and dt. A driver computes it
    /// once per pair class (engine: per pair of ball classes at a rebuild) instead of per contact.
    struct Coef {
        Real k_n = 0;    ///< [N/m]
        Real k_t = 0;    ///< [N/m]
        Real c_n = 0;    ///< C_n = damp_n sqrt(m*) [N s/m]
        Real c_t = 0;    ///< C_t = damp_t sqrt(m*) [N s/m]
        Real mu = 0;     ///< [-]
        Real kick = 0;   ///< dt / (2 m*) [s/kg]
        Real kick_t = 0; ///< 7/2 dt / (2 m*) [s/kg]
    };
    /// The Coef of a pair with effective radius r_eff [m] (unused by this law) and mass m_eff [kg].
    [[gnu::always_inline]] Coef coef(const Params& p, Real /*r_eff*/, Real m_eff,
                                     Real dt) const noexcept {
        const Real sqrt_m = std::sqrt(m_eff);
        const Real kick = dt / (2 * m_eff);
        return {p.k_n, p.k_t, p.damp_n * sqrt_m, p.damp_t * sqrt_m, p.mu, kick, Real(3.5) * kick};
    }
    /// The law with its pair constants precomputed (the hot kernel of the ball-ball loop): unit
    /// normal n, overlap delta [m], contact-point relative velocity v_rel [m/s] (frame.hpp).
    [[gnu::always_inline]] ContactResult evaluate(const Coef& k, const Vec3& n, Real overlap,
                                                  const Vec3& v_rel, ContactState& s,
                                                  Real dt) const noexcept {
        const Real v_n = v_rel.dot(n);
        const Vec3 v_t = v_rel - v_n * n;
        const auto np = detail::normal_part(k.k_n * overlap, k.c_n, v_n, tensile, dt, k.kick);
        const auto tp = detail::tangential_part(k.k_t, k.c_t, k.mu * std::max(np.f_n, Real(0)), n,
                                                v_t, s, dt, k.kick_t);
        return detail::finish(n, np, tp, s);
    }
    [[gnu::always_inline]] ContactResult evaluate(const Params& p, const ContactFrame& c,
                                                  ContactState& s, Real dt) const noexcept {
        return evaluate(coef(p, c.r_eff, c.m_eff, dt), c.normal, c.overlap, c.v_rel, s, dt);
    }
    /// Normal elastic energy U_n = k_n delta^2 / 2 [J].
    Real normal_energy(const Params& p, const ContactFrame& c) const noexcept {
        return Real(0.5) * p.k_n * c.overlap * c.overlap;
    }
    /// U = k_n delta^2 / 2 + k_t |xi|^2 / 2 [J]: the stored energy of the energy balance
    /// (docs/contact.md §7).
    Real stored_energy(const Params& p, const ContactFrame& c,
                       const ContactState& s) const noexcept {
        const Real xi2 =
            s.spring[0] * s.spring[0] + s.spring[1] * s.spring[1] + s.spring[2] * s.spring[2];
        return Real(0.5) * (p.k_n * c.overlap * c.overlap + p.k_t * xi2);
    }
};
static_assert(ContactLaw<LinearLaw>);

/// Hertz-Mindlin with Tsuji damping (Tsuji, Tanaka & Ishida, Powder Technol. 71 (1992) 239; the
/// coefficients as in LIGGGHTS / Di Renzo & Di Maio, Chem. Eng. Sci. 59 (2004) 525):
///   S_n = 2 E* sqrt(R* delta),  F_el = 4/3 E* sqrt(R*) delta^{3/2} = 2/3 S_n delta  [N]
///   beta = ln e / sqrt(ln^2 e + pi^2),  C_n = -2 sqrt(5/6) beta sqrt(S_n m*)      [N s/m]
///   S_t = 8 G* sqrt(R* delta),  C_t = -2 sqrt(5/6) beta sqrt(S_t m*)     [N/m], [N s/m]
///   F_n = F_el - C_n v_n,  F_t* = -S_t xi - C_t v_t,  |F_t| <= mu F_n
/// 1/E* = (1-nu_1^2)/E_1 + (1-nu_2^2)/E_2,  1/G* = 2(2-nu_1)(1+nu_1)/E_1 + 2(2-nu_2)(1+nu_2)/E_2.
struct HertzMindlinLaw {
    struct Params {
        Real e_star = 0;  ///< effective Young's modulus E* [Pa]
        Real g_star = 0;  ///< effective shear modulus G* [Pa]
        Real damp = 0;    ///< -2 sqrt(5/6) beta >= 0 [-]
        Real t_ratio = 0; ///< C_t / C_n = sqrt(S_t / S_n) = sqrt(4 G*/E*) [-]
        Real mu = 0;      ///< sliding friction coefficient [-]
    };
    TensileMode tensile = TensileMode::clamp;

    /// Per-pair constants (see LinearLaw::Coef); the stiffnesses depend on the overlap and stay
    /// in evaluate().
    struct Coef {
        Real e_star = 0;  ///< [Pa]
        Real g_star = 0;  ///< [Pa]
        Real damp = 0;    ///< [-]
        Real t_ratio = 0; ///< [-]
        Real mu = 0;      ///< [-]
        Real r_eff = 0;   ///< R* [m]
        Real m_eff = 0;   ///< m* [kg]
        Real kick = 0;    ///< dt / (2 m*) [s/kg]
        Real kick_t = 0;  ///< 7/2 dt / (2 m*) [s/kg]
    };
    [[gnu::always_inline]] Coef coef(const Params& p, Real r_eff, Real m_eff,
                                     Real dt) const noexcept {
        const Real kick = dt / (2 * m_eff);
        return {p.e_star, p.g_star, p.damp, p.t_ratio, p.mu, r_eff, m_eff, kick, Real(3.5) * kick};
    }
    [[gnu::always_inline]] ContactResult evaluate(const Coef& k, const Vec3& n, Real overlap,
                                                  const Vec3& v_rel, ContactState& s,
                                                  Real dt) const noexcept {
        const Real v_n = v_rel.dot(n);
        const Vec3 v_t = v_rel - v_n * n;
        const Real a = std::sqrt(k.r_eff * overlap); // contact radius [m]
        const Real s_n = 2 * k.e_star * a;
        const Real s_t = 8 * k.g_star * a;
        const Real c_n = k.damp * std::sqrt(s_n * k.m_eff);
        const auto np =
            detail::normal_part(Real(2) / 3 * s_n * overlap, c_n, v_n, tensile, dt, k.kick);
        const auto tp = detail::tangential_part(
            s_t, k.t_ratio * c_n, k.mu * std::max(np.f_n, Real(0)), n, v_t, s, dt, k.kick_t);
        return detail::finish(n, np, tp, s);
    }
    [[gnu::always_inline]] ContactResult evaluate(const Params& p, const ContactFrame& c,
                                                  ContactState& s, Real dt) const noexcept {
        return evaluate(coef(p, c.r_eff, c.m_eff, dt), c.normal, c.overlap, c.v_rel, s, dt);
    }
    /// Normal elastic energy U_n = 8/15 E* sqrt(R*) delta^{5/2} [J] (see LinearLaw::normal_energy).
    Real normal_energy(const Params& p, const ContactFrame& c) const noexcept {
        return Real(8) / 15 * p.e_star * std::sqrt(c.r_eff * c.overlap) * c.overlap * c.overlap;
    }
    /// U = 8/15 E* sqrt(R*) delta^{5/2} + S_t |xi|^2 / 2 [J] (the tangential part with the current
    /// S_t: the incremental Mindlin spring is not conservative when delta changes).
    Real stored_energy(const Params& p, const ContactFrame& c,
                       const ContactState& s) const noexcept {
        const Real a = std::sqrt(c.r_eff * c.overlap);
        const Real xi2 =
            s.spring[0] * s.spring[0] + s.spring[1] * s.spring[1] + s.spring[2] * s.spring[2];
        return Real(8) / 15 * p.e_star * a * c.overlap * c.overlap +
               Real(0.5) * 8 * p.g_star * a * xi2;
    }
};
static_assert(ContactLaw<HertzMindlinLaw>);

} // namespace mw::contact
