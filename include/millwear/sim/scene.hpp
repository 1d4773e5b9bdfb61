#pragma once
/// \file
/// From a validated case (io::CaseSpec) to what the engine needs: contact-law tables, walls
/// (static walls or a mill liner), the initial particles, the time step and the step counts.
#include "millwear/io/case.hpp"
#include "millwear/sim/engine.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace mw::sim {

struct Scene {
    EngineConfig engine;
    Walls walls;
    std::vector<ParticleInit> particles;
    std::vector<std::string> material_names;

    Real dt_scale = 0; ///< 2 sqrt(m_min/k_n) (linear) or the Hertz contact time [s]
    Real m_min = 0;    ///< smallest ball mass [kg]
    bool mill = false;
    // generic scene
    std::int64_t steps = 0; ///< total steps of a generic scene
    // mill scene
    Real omega = 0;           ///< [rad/s]
    Real rpm = 0;             ///< [rev/min]
    Real critical_rpm = 0;    ///< N_c [rev/min]
    Real revolution_time = 0; ///< [s]
    std::int64_t steps_per_revolution = 0;
    std::int64_t settle_steps = 0;
    std::int64_t record_steps = 0;
    std::vector<std::int64_t> balls_per_class;
    std::vector<Real> class_diameters;
    Real charge_mass = 0; ///< [kg]
};

/// Builds the scene. All ranks call it with the same case and get the same scene.
/// Throws InputError (exit 2) for anything the case loader could not check alone: the time step
/// above the stability limit (names `scene.dt`), lifters that do not fit, balls that do not fit.
Scene build_scene(const io::CaseSpec& c);

/// Effective mill rotation speed [rev/min] of a case (rpm or fraction of critical).
Real mill_rpm(const io::CaseSpec& c, Real* critical_rpm = nullptr);

} // namespace mw::sim
