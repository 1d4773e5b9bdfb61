#pragma once
/// \file
/// The wear cycle of PHYSICS.md §8 (Fig. 7.4): DEM window → cell energies → V(i,j) → new heights
/// by minimising S² → next window with the worn liner. `sim` runs the cycle; the profile update
/// itself is a ProfileSolver handed in by the caller (the `millwear` command gives one built on
/// `optimise`, PETSc/TAO), so `sim` never needs PETSc (DESIGN.md §2).
#include "millwear/core/types.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <mpi.h>

#include <functional>
#include <string>
#include <vector>

namespace mw::sim {

/// One profile update: the current grid and the volume to remove per cell.
struct WearProblem {
    MPI_Comm comm = MPI_COMM_NULL;
    const liner::LifterGrid* grid = nullptr; ///< current node positions (s, h) and nodes
    std::vector<Real> volume;                ///< V(i, j) [m^3], row-major i * m + j
    Real length = 0;                         ///< axial length the energies were gathered over [m]
    Real y_min = 0;                          ///< lowest allowed height [m]
    const io::ObjectiveSpec* objective = nullptr;
};

/// Its result.
struct WearOutcome {
    std::vector<Real> heights; ///< new node heights y'(i, j) [m], index i * (m+1) + j
    std::vector<Real> removed; ///< V'(i, j) [m^3]
    int iterations = 0;
    Real s2 = 0;
    std::vector<std::pair<std::string, Real>> terms; ///< each term of S^2 by name
    Real sum_V = 0, sum_V_removed = 0;               ///< [m^3]
    Real max_coplanarity_residual = 0;               ///< [m]
    std::string converged_reason;
    std::vector<int> nodes_at_y_min; ///< node indices (i * (m+1) + j) with y' at y_min
};

using ProfileSolver = std::function<WearOutcome(const WearProblem&)>;

/// What one wear step leaves in /wear/step_NNN.
struct WearStepRecord {
    std::vector<Real> height;           ///< heights before the step [(n+1) * (m+1)] [m]
    std::vector<Real> s;                ///< node arc lengths before the step (radial grids move)
    std::vector<Real> impact, abrasion; ///< cell energies of the window, mean over lifters [J]
    std::vector<Real> predicted;        ///< V [m^3]
    std::vector<Real> removed;          ///< V' [m^3]
    Real power = 0, torque = 0, toe = 0, shoulder = 0, rate = 0;
    int iterations = 0;
    Real s2 = 0, max_coplanarity_residual = 0;
    std::int64_t nodes_at_y_min = 0;

    /// Flat form for checkpoints, and back (sizes from the grid).
    std::vector<Real> pack() const;
    static WearStepRecord unpack(std::span<const Real> v, std::size_t& at);
};

} // namespace mw::sim
