#pragma once
/// \file
/// Private: the S^2 kernels in thesis units (lengths / Weights::length_unit), shared by the plain
/// objective functions and the TAO driver. Not installed, not PETSc.
#include "millwear/optimise/objective.hpp"

#include <array>
#include <vector>

namespace mw::optimise::detail {

/// 2D problem in thesis units.
struct Problem2D {
    int n = 0;               ///< cells; nodes 0..n
    std::vector<Real> s, y0; ///< node positions and initial heights
    std::vector<Real> k;     ///< dX/dy' of each node (0 vertical; (x_o-x_i)/(y_o-y_i) radial)
    std::vector<Real> V;     ///< per cell
    Real L = 0, xo = 0, yo = 0, sigma = 1;
    bool radial = false;
    Weights w;
    /// Radial only: the nodes keep their order, X_i+1 - X_i >= gap_min_i (one per cell), by an
    /// augmented Lagrangian: when rho > 0 the term (max(0, mu + rho g)^2 - mu^2) / (2 rho) with
    /// g = gap_min - (X_i+1 - X_i) and mu = order_mult_i is added.
    std::vector<Real> gap_min, order_mult;
    Real rho = 0;
    /// Volume conservation: the term vol_mult * sum_i V'_i (thesis units) is added; minimising
    /// S^2 with it is minimising with every target V_i lowered by vol_mult / 2.
    Real vol_mult = 0;
    Real X(int i, Real yn) const { return radial ? xo + (yn - yo) * k[i] : s[i]; }
};
Problem2D make_problem(const Profile2D& p, std::span<const Real> V, const Weights& w);
/// S^2 at x (thesis units, one entry per node); adds dS^2/dx into g when g != nullptr.
Real eval_2d(const Problem2D& P, const Real* x, Real* g, Terms* t);
/// Removed area per cell (thesis units^2).
Real removed_area_2d(const Problem2D& P, int i, const Real* x);

/// The smallest gap a radial update leaves between consecutive nodes, as a fraction of their
/// current gap: a cell may narrow to a tenth of its width in one update, never fold over.
inline constexpr Real kGapFraction = 0.1;
/// The ordering constraint's residual max over pairs of |max(g, -mu / rho)| (thesis units) and
/// the multiplier update mu <- max(0, mu + rho g); 0 without the constraint.
Real update_order_2d(Problem2D& P, const Real* x);

/// 3D problem in thesis units. Node values are column-major: x[j * (n + 1) + i].
struct Problem3D {
    int n = 0, m = 0; ///< cells along s and z
    std::vector<Real> s, z;
    std::vector<Real> y0; ///< column-major
    std::vector<Real> V;  ///< index i * m + j
    Weights w;
    /// Method of multipliers for Coplanarity::enforce: when rho > 0 the term
    /// sum_cells (mult c + rho/2 c^2) is added (c in thesis units, mult index i * m + j).
    std::vector<Real> mult;
    Real rho = 0;
    /// Radial only: node (i, j) and (i+1, j) keep their order in s, X(i+1, j) - X(i, j) >=
    /// gap_min, by the augmented Lagrangian term of Problem2D with the same rho (index j n + i).
    std::vector<Real> gap_min, order_mult;
    Real vol_mult = 0; ///< volume conservation, as Problem2D::vol_mult
    /// Node positions in s and dX/dy' (column-major): s_i and 0 on a vertical grid; the current s
    /// and (x_o - s)/(y_o - y) on a radial one.
    std::vector<Real> S, k;
    bool radial = false;
    int col(int i, int j) const { return j * (n + 1) + i; }
    /// s of node (i, j) at height yn (thesis units).
    Real X(int i, int j, Real yn) const {
        const int c = col(i, j);
        return S[c] + (yn - y0[c]) * k[c];
    }
};
Problem3D make_problem(const Grid3D& g, std::span<const Real> V, const Weights& w);
/// The terms of S^2 whose anchor column lies in [j_begin, j_end). xw holds the node columns
/// [jw0, jw0 + ncols) column-major and must cover [j_begin, min(j_end + 2, m + 1)); gw (same
/// layout, may be null) receives the gradient contributions, added.
Real eval_3d(const Problem3D& P, int j_begin, int j_end, int jw0, const Real* xw, Real* gw,
             Terms* t);
/// V'(i, j) in thesis units^3 from the window; with dv, its derivatives by the heights of the
/// corners (i,j), (i+1,j), (i+1,j+1), (i,j+1).
Real removed_volume_3d(const Problem3D& P, int i, int j, int jw0, const Real* xw,
                       std::array<Real, 4>* dv = nullptr);
/// Radial: the same residual and update of the node-order constraint of every z line, from the
/// full column-major vector x.
Real update_order_3d(Problem3D& P, const Real* x);
/// Coplanarity residual c(i, j) (thesis units, see Grid3D) and, with dc, its derivatives by the
/// heights of the same four corners.
Real coplanarity_3d(const Problem3D& P, int i, int j, int jw0, const Real* xw,
                    std::array<Real, 4>* dc = nullptr);

} // namespace mw::optimise::detail
