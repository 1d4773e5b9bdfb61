#pragma once
/// \file
/// `millwear calibrate` (docs/wear.md §6): the wear law of a liner material from one measured
/// lifter life on one case. With adaptive steps the sequence of profiles does not depend on W
/// (a step's hours scale as 1/W), so one run with a trial W to the measured state gives the
/// hours t_trial at which it is reached (interpolated within the step), and
/// W = W_trial t_trial / measured life.
#include "millwear/io/case.hpp"
#include "millwear/sim/run.hpp"

#include <mpi.h>

#include <string>

namespace mw::sim {

struct CalibrationRequest {
    std::string measured; ///< "area_fraction", "volume_fraction" or "max_height"
    Real value = 0;       ///< the measured fraction lost, or the max height left [m]
    Real life_hours = 0;  ///< the measured life [h]
    Real trial_W = 1e-12; ///< [m^3/J]; any value gives the same W (up to the step rounding)
    std::string material; ///< the law's material name; empty: the case's lifters material
};

/// Parses "--measured KIND=VALUE"; InputError naming the option otherwise.
void parse_measured(const std::string& text, CalibrationRequest& req);

/// Runs the case (collective, writes its result file as `millwear run` would) with the trial
/// W, adaptive steps (the case's wear.max_depth_per_step or the default) and the measured state
/// as the only stop criterion, and returns the calibrated law with its provenance. The case's
/// weights are those of its law or its wear.a_impact / wear.a_abrasion. InputError for a bad
/// request, RunFailure when the run ends before the measured state is reached.
io::WearLaw calibrate_law(MPI_Comm comm, const io::CaseSpec& c, const CalibrationRequest& req,
                          const RunOptions& opt);

} // namespace mw::sim
