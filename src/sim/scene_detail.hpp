#pragma once
// Pieces shared by the generic-scene and mill-scene builders (scene.cpp, scene_mill.cpp).
#include "millwear/sim/scene.hpp"

namespace mw::sim {

Vec3 to_vec(const io::Real3& a);
/// Contact-law configuration of a case: materials in case order, pairs from [[interactions]]
/// (pairs no case uses get mu = 0, e = 1: they never meet).
contact::LawConfig law_config(const io::CaseSpec& c);
/// Sets s.dt_scale and s.engine.dt from scene.dt or scene.dt_fraction (needs s.m_min and
/// s.engine.law); refuses a dt above the stability limit, naming scene.dt. Also sets the Verlet
/// skin s.engine.skin = scene.skin x r_min [m].
void choose_time_step(const io::CaseSpec& c, Scene& s, Real r_min, Real v_ref);
/// Which optional records the case asks for ([output]).
Bookkeeping bookkeeping(const io::CaseSpec& c);
/// The engine settings both builders take straight from the case: the contact law, the
/// material names, gravity, the records (bookkeeping) and the slab balance (scene.balance).
void engine_settings(const io::CaseSpec& c, Scene& s);
Scene build_generic_scene(const io::CaseSpec& c);
Scene build_mill_scene(const io::CaseSpec& c, ScenePart part);

} // namespace mw::sim
