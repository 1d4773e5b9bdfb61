#pragma once
/// \file
/// Geometry and kinematics of one active contact, filled by the contact driver and handed to a law.
/// Sign conventions (PHYSICS.md §2): the normal points from i toward j (for a wall contact: from
/// the ball centre toward the wall) and the relative velocity is that of j relative to i at the
/// contact point, so v_n = v_rel . normal < 0 while the pair approaches.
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

struct ContactResult {
    Vec3 force;    ///< force ON i [N] (j receives -force); normal plus tangential part
    Real f_n;      ///< normal force magnitude, repulsive positive, after the tensile clamp [N]
    Vec3 f_t;      ///< tangential force on i [N]
    Real d_impact; ///< energy dissipated by the normal dashpot this step [J] (docs/contact.md)
    Real
        d_abrasion; ///< tangential dissipation: |F_t . v_t| dt sliding, C_t |v_t|^2 dt sticking [J]
    bool sliding;   ///< the Coulomb cap was active this step
    /// Tangential work of this step not booked as abrasion, -F_t . v_t dt - d_abrasion [J]: the
    /// energy the bodies put into (> 0) or took back from (< 0) the tangential spring. With it the
    /// balance is local: energy taken from the bodies = d_impact + d_abrasion + d_spring + change
    /// of the normal elastic energy (docs/contact.md, "energy booking"). 0 when sliding against
    /// v_t.
    Real d_spring = 0;
};

} // namespace mw::contact
