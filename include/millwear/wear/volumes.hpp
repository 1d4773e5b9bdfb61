#pragma once
/// \file
/// Wear volumes from cell energies, time scaling and rate calibration (docs/physics.md §6; Kalala
/// 2008, (4.6), (4.19), §4.5.1, Table 6.3). SI units: J, m, m^3, s.
#include "millwear/core/types.hpp"

#include <span>
#include <vector>

namespace mw::wear {

/// Weights of the two energies in the wear law. Thesis values: Valderrama lab mill
/// a_impact = 0.64, a_abrasion = 1; Eskom mills a_impact = 1, a_abrasion = 0.1.
struct EnergyWeights {
    Real a_impact = 1;
    Real a_abrasion = 1;
};

/// Weighted energy a_impact E_impact + a_abr E_abr per cell (J).
std::vector<Real> weighted_energy(std::span<const Real> e_impact, std::span<const Real> e_abrasion,
                                  const EnergyWeights& w);

/// Energies of the wear cells with the lifter's flank energies added (docs/wear.md §1): the
/// leading flank of axial cell j wears cell (0, j), the trailing flank cell (n - 1, j), whose
/// nodes carry the flank's top edge. `cells` [n m] row-major (J); `flanks` [2 m], the leading
/// flank's cells j = 0..m-1 then the trailing flank's (J), or empty (no flanks: `cells` as is).
/// Throws mw::InputError for mismatched sizes or negative or non-finite flank energies.
std::vector<Real> with_flank_energies(std::span<const Real> cells, std::span<const Real> flanks,
                                      int n, int m);

/// V(i,j) = W (a_impact E_impact(i,j) + a_abr E_abr(i,j)) (m^3), (4.19). Energies (J) per cell,
/// row-major i * m + j, already averaged over the lifters; rate_W in m^3/J. Throws
/// mw::InputError for mismatched sizes, negative or non-finite energies, weights or rate.
std::vector<Real> wear_volumes(std::span<const Real> e_impact, std::span<const Real> e_abrasion,
                               const EnergyWeights& w, Real rate_W);

/// Time acceleration (4.5.1): the recorded window T_window (s) stands for T_real (s) of real
/// operation, so W_sim = W_real T_real / T_window (m^3/J). All arguments > 0.
Real time_scaled_rate(Real W_real, Real T_real, Real T_window);

/// Area under a 2D profile above h = 0 by the trapezoid rule, sum (y_i + y_i+1)/2 (s_i+1 - s_i)
/// (m^2).
Real profile_area(std::span<const Real> s, std::span<const Real> y);

/// Volume under a 3D height grid (y[i * (m+1) + j]) above h = 0, bilinear trapezoid rule (m^3).
Real grid_volume(std::span<const Real> s_nodes, std::span<const Real> z_nodes,
                 std::span<const Real> y);

/// The constant rate W (m^3/J) with which `steps` wear steps, each removing the volume the first
/// step's energies predict (sum_ij V(i,j) = W sum_ij (a_i E_i + a_a E_a)), take away
/// `target_area_fraction` of the area under the initial profile (profile_area(s, y)) over the
/// length L (m):  W = f A_0 L / (steps sum(a_i E_i + a_a E_a)).  This is the thesis' calibration
/// ("one constant rate, 38.5 % of the Lethabo cross-section in 8 steps", §7). Energies per cell of
/// the 2D profile (n = s.size() - 1 entries, or n m with m axial cells summed into each step).
/// f in (0, 1], steps >= 1, A_0 > 0 and a positive weighted energy are required.
Real calibrate_rate_for_area(std::span<const Real> s, std::span<const Real> y,
                             std::span<const Real> e_impact, std::span<const Real> e_abrasion,
                             const EnergyWeights& w, Real length_L, Real target_area_fraction,
                             int steps);

/// Same with a target fraction of a given initial volume V_0 (m^3), e.g. grid_volume() of a 3D
/// lifter: W = f V_0 / (steps sum(a_i E_i + a_a E_a)).
Real calibrate_rate_for_volume(Real initial_volume, std::span<const Real> e_impact,
                               std::span<const Real> e_abrasion, const EnergyWeights& w,
                               Real target_volume_fraction, int steps);

} // namespace mw::wear
