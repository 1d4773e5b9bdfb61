#pragma once
/// \file
/// Logic of `millwear wear` (the thesis' Appendix F program, with TAO instead of fminsearch): read
/// a height profile and a cell energy map, compute V = W (a_i E_i + a_a E_a), minimise S^2, write
/// the new heights and print a report. The command line (CLI11) lives in apps and fills
/// WearToolArgs; this function throws mw::InputError (exit 2) for bad input and mw::RunFailure
/// (exit 1) when the solve fails.
#include "millwear/optimise/objective.hpp"
#include "millwear/wear/volumes.hpp"

#include <iosfwd>
#include <limits>
#include <string>

namespace mw::wear {

struct WearToolArgs {
    /// Heights CSV, read by the case loader's readers (liner::read_profile_csv and
    /// read_height_table_csv), so that a case's lifters.profile / lifters.height_grid is an input
    /// and this tool's output is a case's profile. 2D: columns `s,y` (m), `s_<u>,h_<u>` (u = m,
    /// mm, cm) or this tool's output `s,y_old,y_new` (y_new taken). 3D: one row per grid node,
    /// any order, `s,z,y` (m), `s_<u>,z_<u>,h_<u>` or `s,z,y_old,y_new`; or the height-grid
    /// matrix `s_<u>,z0,z1,...`.
    std::string heights_csv;
    /// Energy map CSV: columns `impact,abrasion` (J per cell), one row per cell in the order
    /// i * m + j, or with extra integer columns `i,j` in any order. Give this or energy_h5.
    std::string energy_csv;
    /// HDF5 result file: /cells/s_nodes [n+1], /cells/z_nodes [m+1], /cells/impact_energy and
    /// /cells/abrasion_energy [n, m]. In 2D the m axial cells are summed and L = z_m - z_0.
    std::string energy_h5;
    std::string output_csv; ///< new heights: 2D `s,y_old,y_new`; 3D `s,z,y_old,y_new`
    EnergyWeights energy_weights{1.0, 0.1};
    Real rate = 0;                 ///< W (m^3/J); 0 = calibrate from target_area_fraction and steps
    Real target_area_fraction = 0; ///< (0, 1]: fraction of the initial area (2D) / volume (3D)
    int steps = 1;                 ///< number of wear steps the calibration target is spread over
    Real length_L = 0;             ///< 2D: length the energies were gathered over (m); 0 = from h5
    Real y_min = -std::numeric_limits<Real>::max(); ///< lowest allowed height (m)
    optimise::Weights weights;
    optimise::Discretisation disc = optimise::Discretisation::vertical; ///< 2D only
    Real pivot_s = 0, pivot_h = 0;                                      ///< 2D radial pivot (m)
    std::string tao_options; ///< extra PETSc options, e.g. "-tao_type bnls"
};

/// Runs the tool; report to `out` and the output CSV from rank 0 only. Returns 0 on success. MPI
/// must be initialised (the 3D solve is distributed over MPI_COMM_WORLD; the small 2D problem is
/// solved on every rank alike). Creates a PetscSession if none is alive.
int wear_tool(const WearToolArgs& args, std::ostream& out);
/// Same, report to std::cout.
int wear_tool(const WearToolArgs& args);

} // namespace mw::wear
