#pragma once
/// \file
/// The profile-update objective S^2 of Kalala (2008) §4.5.2, (4.15)-(4.18), as plain functions
/// with analytic gradients (PETSc-free; the TAO driver is in solve.hpp). Model: docs/physics.md §7.
///
/// Units. Inputs are SI (m, m^3). The objective is evaluated in thesis units: every length is
/// divided by Weights::length_unit (default 0.01 m, the cm of the thesis' profile tables), so
/// volumes are in length_unit^3, slopes are dimensionless and beta is per length_unit. This is
/// what makes the thesis weights (lambda = 10, beta = 1000, ...) mean what they mean in the thesis;
/// in pure SI the smoothing terms would outweigh the volume term by ten orders of magnitude.
/// Gradients returned by the public functions are dS^2/dy' in 1/m (i.e. per metre of height).
#include "millwear/core/types.hpp"
#include "millwear/core/vocabulary.hpp"

#include <array>
#include <span>
#include <string>
#include <vector>

namespace mw::optimise {

/// How the four new corners of a 3D cell are kept in one plane (docs/physics.md §7, (4.20)).
using mw::Coplanarity;
/// "No negative wear" rule: hard upper bound y' <= y, or the thesis' exp(beta (y' - y)) term.
enum class NegativeWear { bound, penalty };
/// Which nodes a cell without volume (V = 0, no energy) holds at their height (docs/physics.md §7):
/// `thesis`: both nodes (2D) / all four corners (3D) of every such cell, as the thesis does;
/// `isolated`: only nodes whose adjacent cells all have V = 0.
enum class FixedNodes { thesis, isolated };
/// Direction in which a 2D node moves (docs/physics.md §3): along its own constant-s line, or along
/// the line through its initial position and the pivot (s_o, h_o).
using mw::Discretisation;

/// Weights of the terms of S^2 (4.15)-(4.18).
struct Weights {
    Real lambda = 10; ///< circumferential slope change (smoothing)
    Real alpha = 0;   ///< circumferential slope vs the initial slope
    Real beta = 1000; ///< exp(beta (y' - y)) term, per length_unit; used with NegativeWear::penalty
    Real delta = 10;  ///< axial slope change (3D)
    /// kappa: the axial slope change weight relative to the grid, added to delta in 3D as
    /// kappa ds^2 dz^4 (ds, dz: mean cell sides in length_unit), the weight at which the axial
    /// term of an odd-even column mode of depth a (16 a^2 / dz^2 per node) weighs like the volume
    /// term of a cell worn a too deep ((ds dz a)^2); it holds that mode, which the cell volumes of
    /// a coplanar update do not see (docs/wear.md "3D: coplanarity and the axial smoothing").
    /// No term with fewer than 2 axial cells (a slice).
    Real axial_smoothing = 0.1;
    Real gamma = 0; ///< axial slope vs initial (3D)
    Coplanarity coplanarity = Coplanarity::enforce;
    Real coplanarity_weight = 1e6; ///< weight of sum c^2 for Coplanarity::penalty
    NegativeWear negative_wear = NegativeWear::bound;
    Real length_unit = 0.01; ///< m; the length in which S^2 is evaluated (see the file comment)
    FixedNodes fixed_nodes = FixedNodes::isolated; ///< nodes held by cells without volume
    /// Remove the predicted total: sum V' = sum V as a constraint (a Lagrange multiplier on
    /// sum V', i.e. one shift of every cell's target V; docs/wear.md §3). false: the thesis'
    /// least squares alone, whose sum V' moves away from sum V where bounds are active.
    bool conserve_volume = true;
    /// How Coplanarity::enforce is solved in 3D: the method of multipliers around TAO's bounded
    /// Newton solver (default, fast), or TAOALMM (PETSc's augmented Lagrangian, first order).
    enum class Enforce { multipliers, almm } enforce_method = Enforce::multipliers;
};

/// A 2D lifter cross-section: nodes s_0 < ... < s_n (m, arc length from the leading edge) with
/// heights y_i (m). length_L (m) is the axial length over which the energies were gathered.
struct Profile2D {
    std::vector<Real> s;
    std::vector<Real> y;
    Real length_L = 0;
    Discretisation disc = Discretisation::vertical;
    Real pivot_s = 0, pivot_h = 0; ///< pivot (s_o, h_o) of the radial discretisation (m)
    /// Per-node floor (m), one per node or empty. Node i's lower bound is max(y_min, y_floor[i])
    /// (never above its start height): e.g. 0 at the end nodes that carry the lifter's flanks
    /// down to the shell, -infinity (or any value <= y_min) elsewhere. Empty: y_min everywhere.
    std::vector<Real> y_floor;
};

/// A 3D lifter height grid: y at node (i, j) is y[i * (m + 1) + j], i over s_nodes (n + 1 of
/// them), j over z_nodes (m + 1). Cell (i, j) = [s_i, s_i+1] x [z_j, z_j+1].
///
/// Vertical discretisation: node (i, j) stays at s_nodes[i]. Radial (docs/physics.md §3, (4.17) per
/// z line): node (i, j) sits at s[k] (k = i * (m + 1) + j; empty s = s_nodes[i]) and moves on the
/// line through (s[k], y[k]) and the pivot (pivot_s, pivot_h): X(y') = s + (y' - y) k_n with
/// k_n = (pivot_s - s) / (pivot_h - y). V' of a cell is then the six signed tetrahedra between
/// the old and the moved corners, slopes use the moved X, and the coplanarity residual is the
/// triple product (P1 - P0) . ((P2 - P0) x (P3 - P0)) / ((s_i+1 - s_i) dz), which is the vertical
/// grid's y0 - y1 + y2 - y3 when nodes do not move in s.
struct Grid3D {
    std::vector<Real> s_nodes;
    std::vector<Real> z_nodes;
    std::vector<Real> y;
    /// Per-node floor (m), layout of y, or empty; node k's lower bound is max(y_min, y_floor[k])
    /// (never above its start height). See Profile2D::y_floor.
    std::vector<Real> y_floor;
    Discretisation disc = Discretisation::vertical;
    Real pivot_s = 0, pivot_h = 0; ///< radial pivot (m)
    std::vector<Real> s;           ///< radial: current s of every node (m), layout of y, or empty
};

/// Result of one profile update.
struct SolveReport {
    std::vector<Real> y_new;   ///< new heights (m), same layout as the input
    std::vector<Real> removed; ///< V' per cell (m^3), same layout as V
    int iterations = 0;
    Real s2 = 0; ///< final S^2 (thesis units, see file comment), including the coplanarity penalty
    Real term_volume = 0, term_lambda = 0, term_delta = 0, term_alpha = 0, term_gamma = 0,
         term_beta = 0, term_coplanarity = 0; ///< each term of S^2, weight included
    Real sum_V = 0, sum_V_removed = 0;        ///< m^3
    Real max_coplanarity_residual = 0; ///< max |y'1 - y'2 + y'3 - y'4| over cells (m); 0 in 2D
    std::string converged_reason;      ///< TAO's reason of the last solve (+ multiplier updates)
    /// True when TAO's last solve converged (reason > 0) and, with enforced coplanarity by
    /// multipliers, the loop met max |c| <= 1e-10 m before its update limit.
    bool converged = false;
    int tao_reason = 0;        ///< TAO's TaoConvergedReason of the last solve (< 0: diverged)
    int multiplier_rounds = 0; ///< multiplier updates (coplanarity, radial order, volume)
    /// Weights::conserve_volume: the shift of every cell's target V that makes sum V' = sum V
    /// (m^3; > 0 asks each cell for more), and whether it did to 1e-3 relative (false where the
    /// bounds and fixed nodes cannot give or keep back that much: sum V' is then as close as
    /// they allow)
    Real volume_shift = 0;
    bool volume_conserved = false;
    std::vector<int> nodes_at_y_min; ///< node indices (input layout) with y' <= y_min (+1e-9 m)
    /// node indices (input layout) held at a per-node floor above y_min (y' <= floor + 1e-9 m)
    std::vector<int> nodes_at_floor;
    /// nodes fixed because none of their cells got a volume (lower = upper bound = y). With
    /// coplanarity enforced the update is y' - y = a_i + b_j, so a fixed node ties a_i + b_j = 0:
    /// one unworn row and one unworn column of cells force y' = y everywhere.
    int fixed_nodes = 0;
};

/// The terms of S^2, each with its weight applied (thesis units).
struct Terms {
    Real volume = 0, lambda = 0, delta = 0, alpha = 0, gamma = 0, beta = 0, coplanarity = 0;
    /// the node-order constraint's augmented Lagrangian while a radial solve runs, and the
    /// volume multiplier's term (both 0 in the reported S^2)
    Real ordering = 0, conserve = 0;
    Real total() const {
        return volume + lambda + delta + alpha + gamma + beta + coplanarity + ordering + conserve;
    }
};

/// Checks a profile: at least 2 nodes, s strictly increasing, sizes equal, L > 0, V one per cell
/// and finite, y_floor empty or one per node and not NaN; radial: no node at the pivot height.
/// Throws mw::InputError naming `source`.
void validate(const Profile2D& p, std::span<const Real> V, const std::string& source = "profile");
/// Same for a 3D grid (V has n * m entries, index i * m + j).
void validate(const Grid3D& g, std::span<const Real> V, const std::string& source = "grid");

/// 2D S^2 (4.15) vertical or (4.16)-(4.17) radial at y_new (m); writes dS^2/dy' (1/m) into grad
/// (same size as y_new) unless grad is empty. Returns the total and, if `terms`, each term.
Real objective_2d(const Profile2D& p, std::span<const Real> V, const Weights& w,
                  std::span<const Real> y_new, std::span<Real> grad, Terms* terms = nullptr);

/// 3D S^2 (4.18) at y_new (layout of Grid3D::y), without the coplanarity equality constraints
/// (the penalty is included when w.coplanarity == penalty).
Real objective_3d(const Grid3D& g, std::span<const Real> V, const Weights& w,
                  std::span<const Real> y_new, std::span<Real> grad, Terms* terms = nullptr);

/// Removed area of the 2D cell i (m^2) between the old and new profile: trapezoid (vertical) or
/// signed pivot triangles (radial); times L it is V'_i.
std::vector<Real> removed_volumes_2d(const Profile2D& p, std::span<const Real> y_new);
/// V'(i, j) of every cell (m^3), index i * m + j.
std::vector<Real> removed_volumes_3d(const Grid3D& g, std::span<const Real> y_new);

/// Signed volume of the tetrahedron (a, b, c, d): (b - a) . ((c - a) x (d - a)) / 6. Positive when
/// (b - a, c - a, d - a) is a right-handed triple.
Real tetra_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// Unsigned volume of the same tetrahedron from its six edge lengths (Cayley-Menger determinant,
/// 288 V^2 = det CM) - only for checking tetra_volume.
Real tetra_volume_cayley_menger(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d);

/// Volume between the old and new surface over one cell (Appendix C; docs/physics.md §7), corners
/// in the order 0 = (s_i, z_j), 1 = (s_i+1, z_j), 2 = (s_i+1, z_j+1), 3 = (s_i, z_j+1); points are
/// (s, height, z). The cell is cut into the two triangles of liner::cell_triangles, (0,1,3) and
/// (1,2,3) along the diagonal 1-3, as the lifter mesh cuts it; the prism between old triangle
/// (a,b,c) and new triangle (a',b',c') is the three tetrahedra (a,b,c,a'), (b,c,a',b'),
/// (c,a',b',c'): six signed tetrahedra in all. Positive when the new surface lies below the old
/// one. For vertical moves it equals dx dz / 6 (d0 + 2 d1 + d2 + 2 d3), d_k = y_k - y'_k.
Real cell_volume_3d(const std::array<Vec3, 4>& old_corners, const std::array<Vec3, 4>& new_corners);

/// Largest |y'(i,j) - y'(i+1,j) + y'(i+1,j+1) - y'(i,j+1)| over the cells (m); radial grids: the
/// normalised triple product of Grid3D (m).
Real max_coplanarity_residual(const Grid3D& g, std::span<const Real> y_new);

} // namespace mw::optimise
