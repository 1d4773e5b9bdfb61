#pragma once
// Pieces shared by the generic-scene and mill-scene builders (scene.cpp, scene_mill.cpp).
#include "millwear/charge/charge.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/sim/lifters.hpp"
#include "millwear/sim/scene.hpp"

#include <optional>
#include <span>
#include <vector>

namespace mw::sim {

Vec3 to_vec(const io::Real3& a);
/// Contact-law configuration of a case: materials in case order, pairs from [[interactions]]
/// (pairs no case uses get mu = 0, e = 1: they never meet).
contact::LawConfig law_config(const io::CaseSpec& c);
/// Sets s.dt_scale and s.engine.dt from scene.dt or scene.dt_fraction (needs s.m_min and
/// s.engine.law); refuses a dt above the stability limit, naming scene.dt. The Hertz scale is that
/// of the pairs that can meet: `balls` (the smallest ball of each ball material) with each other
/// and with `wall_materials` (contact::critical_time_scale). Also sets the Verlet skin
/// s.engine.skin = scene.skin x r_min [m], r_min the smallest ball radius.
void choose_time_step(const io::CaseSpec& c, Scene& s, std::span<const contact::BallSize> balls,
                      std::span<const TypeId> wall_materials, Real v_ref);
/// The smallest ball of material `material` (mass [kg], radius [m]) added to `balls`, or its
/// entry made smaller.
void note_ball(std::vector<contact::BallSize>& balls, TypeId material, Real mass, Real radius);
/// Which optional records the case asks for ([output]).
Bookkeeping bookkeeping(const io::CaseSpec& c);
/// The engine settings both builders take straight from the case: the contact law, the
/// material names, gravity, the records (bookkeeping) and the slab balance (scene.balance).
void engine_settings(const io::CaseSpec& c, Scene& s);
Scene build_generic_scene(const io::CaseSpec& c);
/// The wear grid of a case's lifters ([lifters] present).
liner::LifterGrid lifter_grid(const io::CaseSpec& c);
/// The charge request of a mill case's [charge].
charge::ChargeRequest charge_request(const io::CaseSpec& c);
/// The lifters of a mill case (absent without [lifters] or with count 0).
std::optional<LifterSource> mill_lifters(const io::CaseSpec& c);
/// A mill case's liner and charge request as a run builds them: the lifters from their source
/// and operators (recorded in s.liner and s.notes), the charge.filling held on the free volume
/// with charge.hold_filling (recorded too).
struct MillSetup {
    liner::MillLiner liner;
    charge::ChargeRequest request;
    charge::MillSpace space;
};
MillSetup mill_setup(const io::CaseSpec& c, Scene& s);
/// Speed, time step and step counts of a mill case into `s` (needs s.m_min and s.engine.law;
/// r_min the smallest ball radius).
void mill_timing(const io::CaseSpec& c, Scene& s, Real r_min);
Scene build_mill_scene(const io::CaseSpec& c, ScenePart part);

} // namespace mw::sim
