#pragma once
/// \file
/// The mass and volume of a ball: one formula for every caller, so that a ball's mass is the
/// same bits wherever it is computed (the engine's classes, the scene's time step, the charge's
/// mass, the results).
#include "millwear/core/types.hpp"

namespace mw {

/// rho 4/3 pi of a material of density rho [kg/m^3]: the first factors of a ball's mass, in the
/// order of rho * 4.0 / 3.0 * pi * r * r * r.
constexpr Real mass_per_r3_of(Real density) noexcept {
    return density * 4.0 / 3.0 * pi;
}
/// Mass of a ball of radius r [m] [kg] from its material's mass_per_r3_of(): per_r3 r^3.
constexpr Real ball_mass_per_r3(Real per_r3, Real r) noexcept {
    return per_r3 * r * r * r;
}
/// Mass of a ball of density rho [kg/m^3] and radius r [m] [kg]: bitwise
/// rho * 4.0 / 3.0 * pi * r * r * r.
constexpr Real ball_mass(Real density, Real r) noexcept {
    return ball_mass_per_r3(mass_per_r3_of(density), r);
}
/// Volume of a ball of radius r [m] [m^3]: 4.0 / 3.0 * pi * r * r * r.
constexpr Real ball_volume(Real r) noexcept {
    return 4.0 / 3.0 * pi * r * r * r;
}

} // namespace mw
