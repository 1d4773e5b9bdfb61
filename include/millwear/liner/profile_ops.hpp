#pragma once
/// \file
/// Operators on a lifter profile (a plant's modifications of a lifter, docs/geometry.md §4b):
/// `shim` (a bar under the back of the lifter, which tilts it about its leading foot), `raise`
/// (uniform), `reverse` (the lifter turned round), the check that a profile is a lifter that fits
/// the mill between its neighbours, and the lifter's cross-section area and volume above the
/// shell (what it takes from the mill's free volume). Pure functions on (s, h) profiles and
/// height tables (lifter_grid.hpp conventions: s from the leading edge backwards, h radial height
/// above the shell of radius R). Errors are mw::InputError naming the case file, the operator's key
/// and line (OpSite).
#include "millwear/core/types.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace mw::liner {

/// Where an operator's parameters came from, for its errors: the case file, the operator's key
/// (`lifters.operators.2`) and the line of its table (0 when unknown or from `--set`).
struct OpSite {
    std::string file;
    std::string key;
    std::int64_t line = 0;
};

/// The rigid tilt of a shim of height `bar` [m] under the back of a lifter of base width
/// `base` [m] (arc length along the shell) in a shell of radius `radius` [m]: the lifter turns
/// about its leading foot F (on the shell at s = s_first) until its back foot B (on the shell at
/// s = s_last) stands `bar` above the shell. With the chord c = |FB| = 2R sin(base / 2R) and O the
/// mill axis, triangle O F B' has sides R, c, R - bar, so
///   alpha = acos(c / 2R) - acos((R^2 + c^2 - (R - bar)^2) / (2 R c))  [rad].
/// Throws mw::InputError naming the site unless 0 < bar < c and the triangle exists.
Real shim_tilt(Real base, Real bar, Real radius, const OpSite& site);

/// The profile after a shim of height `bar` [m] (docs/geometry.md §4b): every node (s, h), at the
/// point ((R - h) sin((s - s0)/R), (R - h) cos((s - s0)/R)) of a frame with the axis at the origin
/// and the leading foot F = (0, R), is turned by shim_tilt() about F, backwards side up; its new
/// (s', h') are s0 + R atan2(x', y') and R - |p'|. The back foot B (s_last, 0) becomes a node
/// (at height `bar`: the bar's back face is the trailing flank below it) when the profile ends
/// above the shell; the leading foot stays at (s0, 0). A tilted leading face leans forward over
/// the shell: the (s, h) profile cannot overhang, so its first node is the most forward point of
/// the turned profile, with a radial flank below it (the overhang is filled), and the points it
/// hides are dropped. A face between two nodes turned past the radial anywhere else throws
/// mw::InputError naming the site.
Profile shim_profile(const Profile& p, Real bar, Real radius, const OpSite& site);
/// Every h + dh [m] (s unchanged).
Profile raise_profile(const Profile& p, Real dh);
/// The lifter turned round in its seat: s' = s_first + s_last - s, the node order reversed (the
/// leading face becomes the trailing face; the base [s_first, s_last] stays where it was).
Profile reverse_profile(const Profile& p);

/// The same operators on a height table h(s_i, z_j), column by column (each z column is a
/// cross-section). raise and reverse keep the common s rows exactly. shim: when every column
/// holds the same heights, the table's columns are the shimmed profile of that column (exact);
/// otherwise each column is shimmed exactly and then interpolated linearly (constant beyond its
/// ends) at the s' of the shimmed z-mean cross-section, the table's new common s rows.
HeightTable shim_table(const HeightTable& t, Real bar, Real radius, const OpSite& site);
HeightTable raise_table(const HeightTable& t, Real dh);
HeightTable reverse_table(const HeightTable& t);

/// What a lifter must satisfy in the mill: the N lifters of the case at pitch 2 pi R / N, balls up
/// to `clearance` [m] (the largest ball diameter) between a lifter's top and the axis.
struct LifterFit {
    Real radius = 0;    ///< shell radius R [m]
    int n_lifters = 0;  ///< N >= 1
    Real clearance = 0; ///< every h < R - clearance [m]
};

/// Checks that `p` is a lifter that fits the mill: at least 2 finite nodes, s strictly
/// increasing, the width s_last - s_first below the pitch 2 pi R / N (it leaves a gap to both
/// neighbours), the end nodes (which carry the flanks) on or above the shell (h >= 0), every
/// height below R - clearance. Throws mw::InputError(site, what is wrong and the allowed range)
/// otherwise. (MillLiner's constructor checks the same and more on the mesh, but cannot name the
/// operator that broke the lifter.)
void check_lifter_fits(const Profile& p, const LifterFit& fit, const OpSite& site);
/// The same for every column of a height table.
void check_lifter_fits(const HeightTable& t, const LifterFit& fit, const OpSite& site);

/// Cross-section area [m^2] between the shell (radius R) and the profile, where the profile is
/// above the shell: the integral of h+ (1 - h+ / 2R) ds, h+ = max(h, 0), with h linear in s
/// between nodes (integrated exactly, split where h crosses 0), i.e. the polar area
/// (R^2 - (R - h+)^2) / 2 d(theta) with d(theta) = ds / R. The radial flanks add nothing;
/// heights below 0 (the Lethabo reference line) take nothing from the mill.
Real cross_section_area(std::span<const Real> s, std::span<const Real> h, Real radius);
Real cross_section_area(const Profile& p, Real radius);
/// Volume [m^3] of one lifter of the grid above the shell: the cross-section area of each z
/// line of nodes (its current s, h), integrated over z by the trapezoid rule.
Real lifter_volume(const LifterGrid& g, Real radius);

} // namespace mw::liner
