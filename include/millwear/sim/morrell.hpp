#pragma once
/// \file
/// Morrell's empirical net power of a tumbling mill from its toe and shoulder (Morrell 1993,
/// 1996; docs/output.md "Morrell's power"), set beside the DEM power of a mill run.
#include "millwear/core/types.hpp"

namespace mw::sim {

struct MorrellInput {
    Real length = 0;       ///< mill length L [m]
    Real radius = 0;       ///< radius of the charge at the shell r_m: the shell's inner radius [m]
    Real rev_per_s = 0;    ///< rotational rate N_m [rev/s]
    Real density = 0;      ///< charge bulk density rho (balls and voids) [kg/m^3]
    Real filling = 0;      ///< J, fraction of the mill volume the charge fills [-]
    Real toe_deg = 0;      ///< toe in this project's convention (0 = 12 o'clock, with rotation)
    Real shoulder_deg = 0; ///< shoulder in this project's convention [deg]
    Real gravity = 9.81;   ///< g [m/s^2]
};

struct MorrellPower {
    Real power = 0;   ///< net power P_net [W] (NaN when toe or shoulder is NaN or inputs invalid)
    Real theta_t = 0; ///< toe in Morrell's convention [rad], in [0, 2 pi)
    Real theta_s = 0; ///< shoulder in Morrell's convention [rad], in [0, 2 pi)
    Real arc = 0;     ///< loaded arc from toe to shoulder through 6 o'clock [rad], in (0, 2 pi)
    Real z = 0;       ///< (1 - J)^0.4532 [-]
    Real t_f = 0;     ///< free-fall time from shoulder to toe [s]
    Real t_c = 0;     ///< time a ball spends in the active charge [s]
    Real beta = 0;    ///< fraction of the charge in the active region t_c / (t_f + t_c) [-]
    Real r_i = 0;     ///< radius of the active charge's inner surface [m]
};

/// Morrell's net power (no-load power and the discharge factor K left out):
///   P = pi g L rho N_m r_m / (3 (r_m - z r_i)) [2 r_m^3 - 3 z r_m^2 r_i + r_i^3 (3 z - 2)]
///       (sin theta_S - sin theta_T),   z = (1 - J)^0.4532,
///   r_i = r_m (1 - 2 pi beta J / A)^0.5,  beta = t_c / (t_f + t_c),
///   t_f = (2 rbar (sin theta_S - sin theta_T) / g)^0.5,  t_c = A / (2 pi Nbar),
///   rbar = r_m / 2 (1 + (1 - 2 pi J / A)^0.5),  Nbar = N_m / 2,
/// with A the loaded arc (Morrell: 2 pi + theta_S - theta_T). Morrell's angles are measured
/// from the horizontal on the rising (shoulder) side and grow with the rotation, so
/// theta_Morrell = theta_here + 90 deg (mod 360): 12 o'clock is 90 deg, 6 o'clock 270 deg, and
/// sin theta_Morrell = cos theta_here.
MorrellPower morrell_power(const MorrellInput& in);

} // namespace mw::sim
