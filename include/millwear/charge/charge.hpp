#pragma once
/// \file
/// Ball charge generation for a mill (docs/physics.md §3, docs/case-reference.md [charge]): how
/// many balls of each size make a filling J, and where to put them without any overlap. Pure
/// functions: no MPI, the same answer on every rank for the same request and seed.
#include "millwear/core/types.hpp"

#include <cstdint>
#include <vector>

namespace mw::charge {

/// What the fractions of the size classes are shares of: the number of balls, or their mass (all
/// balls of a charge are of one material, so a mass fraction is a share of the solid volume).
enum class FractionBasis { number, mass };

/// The fractions of the size classes sum to 1 within this (rounded percentages of a plant's
/// make-up, 0.33 + 0.33 + 0.34); they are then scaled to sum to 1 exactly.
inline constexpr Real fraction_sum_tolerance = 0.01;
/// |sum - 1| <= fraction_sum_tolerance, with room for the rounding of the sum (0.33 x 3).
inline bool fractions_sum_to_one(Real sum) noexcept {
    return sum - 1 <= fraction_sum_tolerance * (1 + 1e-9) &&
           1 - sum <= fraction_sum_tolerance * (1 + 1e-9);
}

/// One ball size: diameter (m) and fraction (of all balls or of the charge mass, by
/// ChargeRequest::basis; the fractions sum to 1 within fraction_sum_tolerance).
struct SizeClass {
    Real diameter;
    Real fraction;
};

/// What the case asks for ([charge]): sizes, filling J or an explicit count, bed porosity, seed.
struct ChargeRequest {
    std::vector<SizeClass> sizes;
    FractionBasis basis = FractionBasis::number; ///< what SizeClass::fraction is a share of
    Real filling = 0;       ///< J, fraction of the mill volume pi R^2 L occupied by the bed
    Real porosity = 0.4;    ///< voids fraction of the bed, in [0, 1)
    std::int64_t count = 0; ///< > 0 overrides filling: total number of balls
    std::uint64_t seed = 1; ///< jitter of the lattice sites
};

/// The space available to ball centres.
struct MillSpace {
    Real radius;           ///< R, shell radius (m); the filling refers to pi R^2 L
    Real length;           ///< L (m); balls lie in z in [r, L - r]
    Real clearance_radius; ///< balls must lie inside r_xy <= clearance_radius - r (inside the
                           ///< lifter tips), clearance_radius in (0, R]
};

/// The number fractions of a request (basis number: the fractions scaled to sum 1; basis mass:
/// f_c / d_c^3 scaled to sum 1). Validates the request like balls_for_filling.
std::vector<Real> number_fractions(const ChargeRequest& request, const MillSpace& mill);

/// Number of balls per size class (in the order of `sizes`).
/// Filling: J pi R^2 L (1 - porosity) = sum_c n_c pi d_c^3 / 6 with n_c in the number fractions
/// f_c (number_fractions: by mass, f_c is proportional to the mass fraction / d_c^3, so the
/// solid volume of each class is its mass fraction of the whole); the real solution
/// n_c* = f_c V / sum_k f_k pi d_k^3 / 6 is rounded down and single balls are added to the
/// classes (largest remainder first) while that brings the total volume closer to the target.
/// With count > 0: n_c = count f_c apportioned by largest remainder (sum = count).
/// Allocates nothing that grows with the balls: a case's scale is known before it is built.
/// Throws mw::InputError("charge", key, ...) for any value out of range (keys as in the case file:
/// charge.filling, charge.porosity, charge.count, charge.sizes.<k>.diameter/fraction, mill.*).
std::vector<std::int64_t> balls_for_filling(const ChargeRequest& request, const MillSpace& mill);

/// The ChargeRequest::filling (a fraction of the shell volume pi R^2 L) whose bed fills the
/// fraction `j_free` of the free volume pi R^2 L - lifter_volume (charge.hold_filling: J of the
/// mill's volume inside the lifters, so the ball count follows a change of the lifters):
/// j_free (pi R^2 L - lifter_volume) / (pi R^2 L). `lifter_volume` [m^3] is that of all the
/// lifters above the shell. Throws mw::InputError("charge", "charge.hold_filling", ...) unless
/// 0 <= lifter_volume < pi R^2 L.
Real shell_filling_for_free_volume(Real j_free, const MillSpace& mill, Real lifter_volume);

/// A placed ball: centre (m), radius (m) and index into ChargeRequest::sizes.
struct Ball {
    Vec3 position;
    Real radius;
    int size_class;
};

/// Non-overlapping positions (gap >= 0 between every pair) inside r_xy <= clearance_radius - r,
/// z in [r, L - r], filling the mill from the bottom (y = -clearance_radius) up.
///
/// Method: the size classes are placed from the largest to the smallest diameter. For a class of
/// diameter d the candidate sites are a face-centred cubic lattice with nearest-neighbour distance
/// s = 1.05 d, visited plane by plane in increasing height y (each site jittered by at most
/// 0.45 (s - d), a deterministic hash of the seed and the site), and a site is taken if the ball
/// fits the region and overlaps no ball already placed (hashed cell grids, one per class, cell =
/// that class's diameter). One size gives a jittered FCC bed of solid fraction about 0.64; smaller
/// classes fill the voids of the larger ones and then the space above. Balls are returned in the
/// order of generation (ids in that order). Deterministic for a seed, independent of the number of
/// MPI ranks. Throws mw::InputError("charge", "charge.filling" or "charge.count", ...) if the balls
/// do not fit.
std::vector<Ball> place(const ChargeRequest& request, const MillSpace& mill);

/// Total solid volume sum pi d^3 / 6 of balls (m^3).
Real solid_volume(const std::vector<Ball>& balls);

} // namespace mw::charge
