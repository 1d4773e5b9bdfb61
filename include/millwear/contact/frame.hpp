#pragma once
/// \file
/// Geometry and kinematics of one active contact, filled by the contact driver and handed to a law.
/// Sign conventions (docs/physics.md §2): the normal points from i toward j (for a wall contact:
/// from the ball centre toward the wall) and the relative velocity is that of j relative to i at
/// the contact point, so v_n = v_rel . normal < 0 while the pair approaches.
#include "millwear/core/types.hpp"

namespace mw::contact {

struct ContactFrame {
    Vec3 normal;  ///< unit normal from i toward j (wall contact: from the ball centre to the wall)
                  ///< [-]
    Real overlap; ///< delta = r_i + r_j - |x_j - x_i| > 0 [m]
    Real r_eff;   ///< R* = r_i r_j / (r_i + r_j); wall: r_i [m]
    Real m_eff;   ///< m* = m_i m_j / (m_i + m_j); wall: m_i [kg]
    /// v_j^c - v_i^c with v^c = v + omega x (lever to the contact point) [m/s];
    /// wall: v_wall^c - v_ball^c
    Vec3 v_rel;
};

/// What a law returns for one contact and step. The energies are the continuous integrands of
/// docs/physics.md §4 evaluated with the half-step velocity v of velocity Verlet times the
/// end-of-step velocity v_end that this contact's force produces (v_end = v + F dt/(2 m*) along n,
/// v_t + 7/2 F_t dt/(2 m*) at the contact point), so that the books of an isolated contact close
/// to round-off (docs/contact.md §7).
struct ContactResult {
    Vec3 force; ///< force ON i [N] (j receives -force); normal plus tangential part
    Real f_n;   ///< normal force magnitude, repulsive positive, after the tensile clamp [N]
    Vec3 f_t;   ///< tangential force on i [N]
    /// Energy dissipated by the normal element this step [J]: the dashpot's C_n v_n v_n,end dt;
    /// while the tensile clamp is active the released elastic energy F_el v_n dt.
    Real d_impact;
    /// Tangential dissipation this step [J]: sliding the friction work, max(0, F_t . v_t,end) dt
    /// with F_t the force on i (0 when a spring loaded while sticking pushes the slip on: that
    /// energy comes out of the spring), sticking C_t v_t . v_t,end dt (tangential dashpot).
    Real d_abrasion;
    bool sliding; ///< the Coulomb cap was active this step
    /// What the quadrature gave this step's dissipation below 0 [J] (<= 0): the normal value at
    /// the turning point or of a resting contact jittering about v_n = 0, the sticking dashpot's
    /// likewise. Booked 0 as impact and abrasion (energy maps never go negative), it is the
    /// contact's quadrature remainder, a term of the energy balance; not a wear energy. The
    /// springs' stored energy is not booked per step: the driver takes it from their states
    /// (ContactLaw::stored_energy).
    Real d_quadrature = 0;
};

} // namespace mw::contact
