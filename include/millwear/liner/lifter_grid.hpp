#pragma once
/// \file
/// Lifter height fields h(s, z) and their wear grid (docs/physics.md §3). s [m] is the arc length
/// along the shell from the lifter's leading edge backwards (against the rotation), z [m] the axial
/// position, h [m] the radial height above the shell. Builders: rectangle and trapezoid shapes,
/// (s, h) profile tables, full (s, z) height tables; resampling rules in docs/geometry.md §4.
#include "millwear/core/types.hpp"
#include "millwear/core/vocabulary.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace mw::liner {

/// Linear interpolation of (xs, ys) at x, xs strictly increasing; constant beyond the ends.
Real interpolate(std::span<const Real> xs, std::span<const Real> ys, Real x);

/// How nodes move when wear changes their height (thesis 4.5.2.1 and 4.5.2.2).
using mw::Discretisation;

/// How the profile is turned into s nodes.
enum class Resample : std::uint8_t {
    uniform, ///< `segments` equal cells over [s_first, s_last]
    corners, ///< every corner of the profile is a node; cells spread over the straight pieces in
             ///< proportion to their length, spaced inside each piece by GridOptions::spacing
    keep     ///< the profile's own nodes
};

/// How Resample::corners spaces the nodes inside each straight piece of the profile.
enum class Spacing : std::uint8_t {
    graded, ///< cosine-graded, s = a + (b - a)(1 - cos(pi k / n_p)) / 2: smallest at the corners
    uniform ///< equal cells
};

/// A 2D profile, leading edge at small s; s strictly increasing [m].
struct Profile {
    std::vector<Real> s, h;
    std::string source; ///< file or key it came from (error messages)
};

/// Rectangle `width` x `height` [m]: h = height on [0, width]; the vertical faces are the flanks.
Profile rectangle_profile(Real width, Real height, const std::string& source = "lifters.shape");
/// Trapezoid with base `base_width` on the shell, `height`, leading face at `front_angle_deg` to
/// the shell and trailing face at `back_angle_deg` (both in (0, 90]; 90 = vertical flank). Nodes:
/// (0, 0), (height/tan(front), height), (base - height/tan(back), height), (base, 0); a 90 degree
/// face is a flank instead (first/last node at full height). Throws mw::InputError (source,
/// "lifters.shape.<key>") for non-positive sizes, angles outside (0, 90], or a top narrower than 0.
Profile trapezoid_profile(Real base_width, Real height, Real front_angle_deg, Real back_angle_deg,
                          const std::string& source = "lifters.shape");
/// Profile table: CSV with a header naming the columns s_m,h_m | s_mm,h_mm | s_cm,h_cm (the two
/// units may differ, either order), or the files of `millwear wear` in metres: its input `s,y`
/// and its output `s,y_old,y_new` (the new heights y_new are the profile). `#` comments and blank
/// lines allowed, at least 2 rows, s strictly increasing. Throws mw::InputError (path, column,
/// line) naming the headers allowed.
Profile read_profile_csv(const std::string& path);

/// A full height table h(s_i, z_j) [m], h index i * z.size() + j.
struct HeightTable {
    std::vector<Real> s, z, h;
    std::string source;
};
/// Height table CSV, `#` comments allowed, in one of two layouts:
/// - a matrix: the first data line is `s_<unit>,z0,z1,...` (unit m, mm or cm; z values in that
///   unit), then one line per s: `s,h(s,z0),h(s,z1),...` in the same unit; s and z strictly
///   increasing;
/// - one node per row, columns named s_<unit>, z_<unit>, h_<unit> in any order, or the files of
///   `millwear wear` in metres: its input `s,z,y` and its output `s,z,y_old,y_new` (y_new taken);
///   rows in any order, every node of the (s, z) grid exactly once.
HeightTable read_height_table_csv(const std::string& path);
/// Whether a height file is a 3D table (read_height_table_csv: a z column, or a matrix header)
/// rather than a 2D profile (read_profile_csv). Throws mw::InputError when it cannot be read.
bool is_height_table_csv(const std::string& path);

struct GridOptions {
    int segments = 19;      ///< cells around the profile (ignored by Resample::keep)
    int axial_segments = 1; ///< cells along z (ignored when a height table is kept)
    Resample resample = Resample::corners;
    Spacing spacing = Spacing::graded; ///< inside the pieces of Resample::corners
    Discretisation discretisation = Discretisation::vertical;
    Real pivot_s = 0, pivot_h = 0; ///< radial pivot P = (s_o, h_o) [m]
    std::string source = "<case>"; ///< case file named by errors in these options (keys lifters.*)
};

/// The wear grid of one lifter: nodes (i, j), i = 0..n around the profile, j = 0..m along z.
struct LifterGrid {
    std::vector<Real> s_nodes; ///< n+1 initial arc-length nodes [m]
    std::vector<Real> z_nodes; ///< m+1 axial nodes, 0 .. L [m]
    std::vector<Real> s, h;    ///< current node positions in the (s, h) plane, index i*(m+1)+j
    std::vector<Real> s0, h0;  ///< initial node positions (radial discretisation lines)
    Discretisation discretisation = Discretisation::vertical;
    Real pivot_s = 0, pivot_h = 0;

    int n() const noexcept { return static_cast<int>(s_nodes.size()) - 1; }
    int m() const noexcept { return static_cast<int>(z_nodes.size()) - 1; }
    std::size_t index(int i, int j) const noexcept {
        return static_cast<std::size_t>(i) * static_cast<std::size_t>(m() + 1) +
               static_cast<std::size_t>(j);
    }
    Real length() const { return z_nodes.back(); }
    /// New node heights y'(i, j) (index i*(m+1)+j) [m]. Vertical: s stays. Radial (4.17):
    /// s' = s_o + (y' - h_o)(s_o - s_i)/(h_o - h_i) with (s_i, h_i) the initial node.
    /// Throws std::invalid_argument on a wrong size or a non-finite height.
    void set_heights(std::span<const Real> heights);
};

/// Grid from a 2D profile, extruded over z in [0, length] with opt.axial_segments uniform cells.
/// Throws mw::InputError (opt.source, "lifters.segments" etc.) on bad options and
/// (profile.source, ...) on a bad profile.
LifterGrid make_grid(const Profile& profile, Real length, const GridOptions& opt);
/// Grid from a height table. Resample::keep keeps its s and z nodes (z must run from 0 to
/// `length`); otherwise s nodes follow the rule on the z-averaged profile, z nodes are uniform,
/// heights are interpolated bilinearly.
LifterGrid make_grid(const HeightTable& table, Real length, const GridOptions& opt);

/// Per-node floor of the profile update (docs/physics.md §3, §7), layout of LifterGrid::h [m]: the
/// end nodes i = 0 and i = n (every z) carry the lifter's flanks (or its edges) down to the shell
/// and must stay on or above it, h >= 0; interior nodes have no floor of their own (-infinity), so
/// wear.y_min alone bounds them and may be negative (heights measured from a reference line, e.g.
/// the Lethabo valley line, docs/validation.md §3).
std::vector<Real> shell_floor(const LifterGrid& grid);

/// Interior corners of a profile: nodes where the slope changes by more than 1e-9 (relative).
std::vector<int> profile_corners(const Profile& profile);

} // namespace mw::liner
