#pragma once
/// \file
/// Real operating time and lifter life of the wear cycle (docs/wear.md §6): how many hours a
/// wear step stands for (fixed, or adaptive: at most a depth per step), the state of the profile
/// the replacement criteria look at, and the life, interpolated within the step.
#include "millwear/core/types.hpp"
#include "millwear/io/case.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/sim/wear_cycle.hpp"

#include <functional>
#include <limits>
#include <span>
#include <string>
#include <vector>

namespace mw::output {
class H5File;
}

namespace mw::sim {

/// The hours of one wear step and the W per joule of its window's energy that gives them.
struct StepTime {
    Real hours = std::numeric_limits<Real>::quiet_NaN(); ///< [h]; NaN: no real time
    Real rate = 0; ///< V / (weighted energy of the window) [m^3/J]
};

/// Whether the wear spec has real time (a law or wear.rate_real with wear.real_time).
bool has_real_time(const io::WearSpec& w) noexcept;

/// The predicted depth rate of the hottest cell [m/h] for a law W [m^3/J of real time]: the
/// weighted energy per second of the window (a_i E_i + a_a E_a) / T_window times W and 3600 s,
/// divided by the cell's plan area ds dz on the current grid.
Real max_depth_rate(const liner::LifterGrid& g, std::span<const Real> e_impact,
                    std::span<const Real> e_abrasion, Real a_impact, Real a_abrasion, Real W,
                    Real window_s);

/// The hours of a step of a law or real_time spec (fixed: as given; adaptive: the hottest cell's
/// predicted depth is wear.max_depth_per_step) and the rate per window joule,
/// W hours 3600 / T_window. Throws RunFailure when no cell has energy.
StepTime plan_step(const io::WearSpec& w, const liner::LifterGrid& g,
                   std::span<const Real> e_impact, std::span<const Real> e_abrasion, Real window_s);

/// The largest drop of a node in an update [m] (before - after; 0 if none).
Real max_node_drop(std::span<const Real> before, std::span<const Real> after);

/// An adaptive step's update: solves with the planned hours and, while the largest node drop
/// exceeds wear.max_depth_per_step by more than 2 % (smoothing and bounds move nodes further
/// than a cell's mean depth) or is below half of it (the hottest cell's nodes held by a bound),
/// scales the hours by max_depth / drop (at most 4) and solves again (at most 4 solves).
/// `solve(rate)` returns the update for that rate per window joule. Fixed steps and steps without
/// real time solve once.
WearOutcome solve_timed(const io::WearSpec& w, std::span<const Real> before, StepTime& t,
                        const std::function<WearOutcome(Real rate)>& solve);

/// The profile quantities the replacement criteria read.
struct ProfileState {
    Real volume_lost_fraction = 0; ///< of the run's starting lifter (sum V' / V_0)
    Real max_height = 0; ///< the highest node of the profile, lowest over the axial node lines [m]
    Real min_thickness = 0; ///< the lowest node above wear.y_min [m]
};
ProfileState profile_state(const liner::LifterGrid& g, std::span<const Real> heights, Real y_min,
                           Real volume_lost_fraction);

/// The volume V_0 of the run's starting lifter (the trapezoid volume above h = 0 of the
/// heights of the first step, the thesis' area times length on a slice) [m^3].
Real start_volume(const liner::LifterGrid& g, std::span<const Real> heights0);

/// Books the real time and profile state of a taken update into `r` (heights before the step
/// in r.height, after in o.heights): the step's service hours (cumulative from `start_hours`,
/// the lifters' age at the start of the run, plus the steps `done` before it), the volume lost
/// since the start (sum V' over the steps / start_volume), heights and the largest node drop.
void book_profile_state(const liner::LifterGrid& g, const io::WearSpec& w,
                        std::span<const WearStepRecord> done, Real start_hours, WearStepRecord& r,
                        const WearOutcome& o);

/// The lifter life of a run so far: the earliest criterion met, interpolated within its step.
struct LifeResult {
    Real hours = std::numeric_limits<Real>::quiet_NaN(); ///< NaN: none met
    std::string criterion;                               ///< e.g. "max height limit 80 mm"
    std::string when;                                    ///< e.g. "during step 8"
    std::int64_t step = 0;                               ///< the step it was met in (from 1)
    bool met() const noexcept { return !std::isnan(hours); }
};
/// From the booked steps (their service hours, profile states and window loads) and the
/// service hours at the start of the run. Profile criteria are interpolated linearly in hours
/// between the step's start and end states; power and shoulder drops between the windows that
/// bracket them (a window measures the profile at the start of its step).
LifeResult find_life(const io::LifeSpec& life, std::span<const WearStepRecord> steps,
                     Real start_hours);

/// "lifter life: 57,700 h (max height limit 80 mm reached during step 8)", or the line of a run
/// that met no criterion.
std::string life_line(const io::WearSpec& w, const LifeResult& life,
                      std::span<const WearStepRecord> steps);

/// The /wear `mode` attribute and its stderr note: "law", "real_time", "calibrated on this run
/// (...)" or "rate per window joule (no real time)".
std::string wear_mode_text(const io::WearSpec& w);

/// Angle of a charge centre (x, y) in the mill frame of docs/output.md [deg] (NaN for w = 0).
Real charge_angle_deg(Real x_sum, Real y_sum, Real w_sum);

/// The /wear attributes of the wear mode, the law, the time steps and the life (`mode`,
/// `start_service_hours`, `law_*`, `time_steps`, `life_hours`, `life_criterion`, `life_line`).
void write_life_attrs(output::H5File& f, const io::WearSpec& spec,
                      std::span<const WearStepRecord> steps, Real start_hours);

/// 57726.4 -> "57,726"; below 100 h three digits (0.8333 -> "0.833").
std::string thousands(Real hours);

} // namespace mw::sim
