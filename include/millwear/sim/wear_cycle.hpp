#pragma once
/// \file
/// The wear cycle of docs/physics.md §8 (Fig. 7.4): DEM window → cell energies → V(i,j) → new
/// heights by minimising S² → next window with the worn liner. `sim` runs the cycle; the profile
/// update itself is a ProfileSolver handed in by the caller (the `millwear` command gives one built
/// on `optimise`, PETSc/TAO), so `sim` never needs PETSc (docs/architecture.md §1).
#include "millwear/core/types.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <mpi.h>

#include <array>
#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace mw::liner {
class MillLiner;
}
namespace mw::output {
class H5File;
struct WearFrame;
} // namespace mw::output

namespace mw::sim {

/// One profile update: the current grid and the volume to remove per cell.
struct WearProblem {
    MPI_Comm comm = MPI_COMM_NULL;
    const liner::LifterGrid* grid = nullptr; ///< current node positions (s, h) and nodes
    std::vector<Real> volume;                ///< V(i, j) [m^3], row-major i * m + j
    Real length = 0;                         ///< axial length the energies were gathered over [m]
    Real y_min = 0;                          ///< lowest allowed height [m]
    const io::ObjectiveSpec* objective = nullptr;
    io::FixedNodes fixed_nodes = io::FixedNodes::isolated; ///< nodes held by cells without V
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
    /// The solver met its tolerances: TAO's last solve converged and, with enforced coplanarity,
    /// the multiplier rounds met the residual tolerance. A step that did not is warned about
    /// (and stops the run with wear.require_convergence).
    bool converged = false;
    int multiplier_rounds = 0;       ///< multiplier updates of enforced coplanarity (else 0)
    int fixed_nodes = 0;             ///< nodes held because cells around them have no V
    std::vector<int> nodes_at_y_min; ///< node indices (i * (m+1) + j) with y' at y_min
};

using ProfileSolver = std::function<WearOutcome(const WearProblem&)>;

/// Names of the terms of S^2 in the order of WearStepRecord::terms (docs/physics.md §7).
inline constexpr std::array<const char*, 7> kS2Terms{"volume", "lambda", "delta",      "alpha",
                                                     "gamma",  "beta",   "coplanarity"};

/// The scalars of a wear step's row in the table against lifter age (docs/output.md "/wear
/// table"), in the order of AgeRow::value; the energies are those of the step's recorded window.
inline constexpr std::array<const char*, 10> kAgeScalars{"power_W",
                                                         "toe_deg",
                                                         "shoulder_deg",
                                                         "charge_angle_deg",
                                                         "fit_intercept_m_s",
                                                         "fit_slope_per_s",
                                                         "ball_ball_impact_J",
                                                         "ball_ball_abrasion_J",
                                                         "ball_lifter_impact_J",
                                                         "ball_lifter_abrasion_J"};
inline constexpr std::array<const char*, kAgeScalars.size()> kAgeUnits{
    "W", "deg", "deg", "deg", "m/s", "1/s", "J", "J", "J", "J"};
/// Index of the first energy of kAgeScalars (the energies are summed over the blocks, the other
/// scalars are rates or angles of each block).
inline constexpr std::size_t kAgeFirstEnergy = 6;
inline constexpr std::size_t kAgeFitSlope = 5;

/// One wear step's row of the table against lifter age: each scalar of the step's window and its
/// spread over the window's recording blocks (output.blocks), and the window's spectra.
struct AgeRow {
    /// the window's value: power, toe, shoulder and charge angle as /summary finds them for a
    /// window, the fit over the window's samples, the energies summed over the window
    std::array<Real, kAgeScalars.size()> value{};
    /// sample standard deviation over the blocks of each block's value (an energy: the block's
    /// energy times the number of blocks, what the window would book at that block's rate); NaN
    /// with fewer than 2 blocks that have a value
    std::array<Real, kAgeScalars.size()> sd{};
    std::int64_t blocks = 0;     ///< blocks of the window
    std::vector<Real> per_block; ///< [blocks * kAgeScalars] each block's value (energies: its own)
    std::vector<Real> spectra;   ///< the window's spectra, reduce_spectra() (empty: none)

    AgeRow() {
        value.fill(std::numeric_limits<Real>::quiet_NaN());
        sd.fill(std::numeric_limits<Real>::quiet_NaN());
    }
};

/// What one wear step leaves in /wear/step_NNN.
struct WearStepRecord {
    std::vector<Real> height;           ///< heights before the step [(n+1) * (m+1)] [m]
    std::vector<Real> s;                ///< node arc lengths before the step (radial grids move)
    std::vector<Real> impact, abrasion; ///< top-cell energies of the window, mean over lifters [J]
    /// flank energies per axial cell, leading flank j = 0..m-1 then trailing, mean over lifters
    /// [2 m] [J] (zeros where the lifter has no flank); they wear the end cells (docs/wear.md §1)
    std::vector<Real> flank_impact, flank_abrasion;
    std::vector<Real> predicted; ///< V [m^3], flank energies included
    std::vector<Real> removed;   ///< V' [m^3]
    Real power = 0, torque = 0, toe = 0, shoulder = 0, rate = 0;
    int iterations = 0;
    Real s2 = 0, max_coplanarity_residual = 0;
    std::int64_t nodes_at_y_min = 0;
    bool converged = false;
    std::string converged_reason;
    int multiplier_rounds = 0;
    int fixed_nodes = 0;
    std::array<Real, kS2Terms.size()> terms{}; ///< each term of S^2 (thesis units), kS2Terms
    // real time and the profile's state (docs/wear.md §6); NaN hours: no real time
    Real hours = std::numeric_limits<Real>::quiet_NaN();         ///< this step's hours [h]
    Real service_hours = std::numeric_limits<Real>::quiet_NaN(); ///< cumulative, end [h]
    Real charge_angle = std::numeric_limits<Real>::quiet_NaN();  ///< /charge centre, window [deg]
    Real volume_lost_fraction = 0; ///< of the starting lifter, at the end of the step
    Real max_height_before = 0, max_height_after = 0;       ///< [m] (ProfileState)
    Real min_thickness_before = 0, min_thickness_after = 0; ///< [m]
    Real max_depth = 0;                                     ///< largest node drop of the update [m]
    int solves = 1;                                         ///< profile solves of an adaptive step
    AgeRow age; ///< the step's row of the table against lifter age

    /// Books a taken profile update: V', the solver's record and the nodes that reached y_min
    /// in this step (not those that started there, like a profile's base nodes), which it
    /// returns (the replacement criterion). `height` must still hold the heights before the step.
    std::vector<int> take(const WearOutcome& o, Real y_min);

    /// Flat form for checkpoints, and back (sizes from the grid). `timed`: the record has the
    /// real-time fields (checkpoints before them do not); `aged`: it has the AgeRow
    /// (checkpoint format 9 on).
    std::vector<Real> pack() const;
    static WearStepRecord unpack(std::span<const Real> v, std::size_t& at, bool timed = true,
                                 bool aged = true);
};

/// Collective: the worn lifter of every wear frame into the result file, for the ParaView series
/// OUT.wear.xdmf (docs/output.md "/wear"). Frame k < K = steps.size() is the profile before step
/// k with that step's window; frame K is `failed`'s (the profile before the failed step and its
/// window) or, without one, the profile after the last step (liner.grid()), whose energies are
/// NaN (no window ran on it). Each frame: /wear/step_{k:03}/mesh/{vertices [V, 3], triangles
/// [F, 3]} of one lifter (lifter 0 at rotation 0, the mill frame: the lifter stays in place from
/// frame to frame; triangle t is local facet t of MillLiner), the attribute `service_hours`
/// (the profile's age: `start_hours` for frame 0, then the service hours at the end of step k-1;
/// NaN without real time), and /wear/step_{k:03}/facets/{impact_energy_per_area,
/// abrasion_energy_per_area} (J/m^2: the cell's energy, mean over the lifters, over the area of
/// its two top facets; a flank facet: its axial cell's flank energy over the two flank facets'
/// area, 0 on a flank worn to no area) and height_loss (m: frame 0's node height minus this
/// frame's, mean over the facet's grid nodes; a flank facet: over its end nodes j, j+1). Returns
/// the frames for output::write_xdmf_wear(). A frame whose lifter the liner refuses (it cannot
/// be: every frame's profile is one the DEM ran on) is left out.
std::vector<output::WearFrame> write_wear_meshes(output::H5File& f, const liner::MillLiner& liner,
                                                 std::span<const WearStepRecord> steps,
                                                 const WearStepRecord* failed, Real start_hours);

/// What a wear step's group `grp` holds of its grid (n x m cells): `height` and `s` before the
/// step, the window's `impact_energy`, `abrasion_energy` and `predicted_volume`; with `updated`
/// (the update was taken) also `removed_volume`, and with `flanks` the flank faces' energies
/// `flank_impact_energy`, `flank_abrasion_energy` [2, m].
struct StepDatasets {
    bool updated = true;
    bool flanks = true;
};
void write_step_datasets(output::H5File& f, const std::string& grp, const WearStepRecord& r, int n,
                         int m, StepDatasets what = {});
/// The attributes of a wear step's profile update on `grp`: its real time (`hours`,
/// `service_hours`), W, the lifter after it (`volume_lost_fraction`, `max_height_m`,
/// `min_thickness_m`, `max_depth_m`, `nodes_at_y_min`) and the solver's `solves`, `iterations`
/// and `objective_S2`.
void write_update_attrs(output::H5File& f, const std::string& grp, const WearStepRecord& r);

} // namespace mw::sim
