// `millwear check`: what a case builds, its scale before anything grows with the balls, then the
// scene itself (the charge placed, every check of the liner) and this machine's speed.
#include "millwear/contact/table.hpp"
#include "millwear/core/error.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/scene.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <ostream>

namespace mw::sim {
namespace {

/// The run-time model against measured runs (docs/case-reference.md, "millwear check"): a run
/// takes (balls and ghosts of the largest part x steps) / (this machine's dense-bed rate) x
/// run_time_factor, likely within [run_time_low, run_time_high] x that. The runs of the cases in
/// cases/ on a loaded 2-core machine (bench/results/check_estimate.csv, check_tumbling.csv) took
/// 0.59 to 2.9 times the estimate, a tumbling charge 0.79 to 2.0 times.
constexpr double run_time_factor = 1.0;
constexpr double run_time_low = 0.5;
constexpr double run_time_high = 3.0;

std::string mm(Real m) {
    return fmt::format("{:.4g} mm", 1e3 * m);
}

/// This rank's rate of particle-steps per second on a dense bed of the case's smallest balls
/// (a touching cubic lattice in a box under gravity, the case's law and time step): a settled
/// charge is about that dense. Each rank measures its own bed on its own (MPI_COMM_SELF), all at
/// once, so the cores are as busy as in the run.
double bed_rate(const io::CaseSpec& c, const Scene& s, const ScenePlan& p, std::int64_t own_balls,
                std::int64_t& bed_balls) {
    const std::int64_t n_cal = std::clamp<std::int64_t>(own_balls, 8, 4000);
    // the smallest ball of the whole case (a rank's part may have none: a one-ball slice's
    // balls all lie in one slab)
    const Real r_min = p.r_min;
    TypeId mat = 0;
    if (c.charge) {
        mat = static_cast<TypeId>(c.material_index(c.charge->material));
    } else {
        Real r = std::numeric_limits<Real>::infinity();
        for (const auto& q : c.particles)
            if (q.radius < r) {
                r = q.radius;
                mat = static_cast<TypeId>(c.material_index(q.material));
            }
    }
    const int side = std::max(2, static_cast<int>(std::cbrt(static_cast<double>(n_cal))));
    const Real h = 2 * r_min;
    std::vector<ParticleInit> cal;
    for (int i = 0; i < side; ++i)
        for (int j = 0; j < side; ++j)
            for (int k = 0; k < side; ++k)
                cal.push_back({Vec3((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h),
                               Vec3(0.01 * ((i + j + k) % 3 - 1), 0, 0), Vec3::Zero(), r_min, mat});
    bed_balls = static_cast<std::int64_t>(cal.size());
    const Real a = side * h;
    const geometry::StaticWalls box =
        geometry::box_walls(Vec3::Zero(), Vec3(a, a, a), mat, /*open_top=*/true);
    EngineConfig ecfg = s.engine;
    ecfg.z_min = 0;
    ecfg.z_max = a;
    Engine eng(MPI_COMM_SELF, ecfg, Walls(box), cal);
    eng.set_recording(true);
    eng.run(20); // warm up
    const int cal_steps = 200;
    const auto t0 = std::chrono::steady_clock::now();
    eng.run(cal_steps);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return static_cast<double>(cal.size()) * cal_steps / std::max(el, 1e-9);
}

/// Largest overlap of a ball (mass m, radius r) on a flat wall, under its own weight and at the
/// impact speed v, undamped [m]: linear k delta = m g and 1/2 k delta^2 = 1/2 m v^2; Hertz
/// 4/3 E* sqrt(r) delta^{3/2} = m g and delta = (15 m v^2 / (16 E* sqrt(r)))^{2/5}.
void wall_overlaps(const Scene& s, TypeId ball, TypeId wall, Real m, Real r, Real g, Real v,
                   Real& weight, Real& impact) {
    const contact::LawConfig& law = s.engine.law;
    if (law.model == ContactModel::linear) {
        weight = m * g / law.k_n;
        impact = v * std::sqrt(m / law.k_n);
    } else {
        const Real e = contact::effective_youngs(law.materials[ball], law.materials[wall]);
        weight = std::pow(m * g / (4.0 / 3.0 * e * std::sqrt(r)), 2.0 / 3.0);
        impact = std::pow(15.0 * m * v * v / (16.0 * e * std::sqrt(r)), 0.4);
    }
}

void print_mill(const io::CaseSpec& c, const ScenePlan& p, std::ostream& out) {
    const io::MillSpec& mill = *c.mill;
    out << fmt::format("mill: D = {:.4g} m, L = {:.4g} m; shell \"{}\", end walls \"{}\"\n",
                       mill.diameter, mill.length, mill.material,
                       mill.end_wall_material.empty() ? mill.material : mill.end_wall_material);
    const bool shell = mill.speed.critical_diameter == io::CriticalDiameter::shell;
    out << fmt::format(
        "speed: {:.4g} rpm = {:.4g} % of critical ({}), N_c = 42.3 / sqrt(D_c) = {:.4g} rpm with "
        "D_c = {} = {:.4g} m (mill.speed.critical_diameter = \"{}\"); {:.5g} s per revolution, "
        "anticlockwise seen from +z\n",
        p.rpm, 100 * p.rpm / p.critical_rpm,
        mill.speed.rpm ? "from mill.speed.rpm" : "mill.speed.fraction_critical", p.critical_rpm,
        shell ? "D" : "D - d_max", p.critical_diameter, shell ? "shell" : "shell_minus_ball",
        p.revolution_time);
    if (!p.lifters) {
        out << "lifters: none (a smooth shell)\n";
        return;
    }
    const LifterSummary& l = *p.lifters;
    out << fmt::format("lifters: {} x {}; height {}, base width {} along the shell\n", l.count,
                       l.source, mm(l.height), mm(l.base_width));
    out << fmt::format("  faces: leading {:.4g} deg, trailing {:.4g} deg to the shell "
                       "(lifters.shape.front_angle_deg convention; as industry face angles from "
                       "the radial: {:.4g} deg, {:.4g} deg)\n",
                       l.front_angle_deg, l.back_angle_deg, 90 - l.front_angle_deg,
                       90 - l.back_angle_deg);
    out << fmt::format("  wear cells: {} around x {} along = {} per lifter; {} to {} along s "
                       "({}), {} along the mill\n",
                       l.cells_around, l.cells_along, l.cells_around * l.cells_along,
                       mm(l.cell_min), mm(l.cell_max), l.spacing,
                       mm(c.mill->length / l.cells_along));
}

void print_charge(const io::CaseSpec& c, const ScenePlan& p, std::ostream& out) {
    const io::ChargeSpec& ch = *c.charge;
    out << fmt::format("charge: J = {:.4g} ({}, porosity {:g}), \"{}\" of {:g} kg/m^3, fractions "
                       "by {} (charge.fraction_by)\n",
                       p.filling, ch.filling ? "charge.filling" : "from charge.count", p.porosity,
                       ch.material, p.density,
                       ch.fraction_by == io::FractionBasis::mass ? "mass" : "number");
    for (std::size_t k = 0; k < p.balls_per_class.size(); ++k)
        out << fmt::format("  size class {}: d = {}, {} balls, {:.4g} kg ({:.3g} % of the mass, "
                           "{:.3g} % of the number)\n",
                           k, mm(p.class_diameters[k]), p.balls_per_class[k], p.class_mass[k],
                           100 * p.class_mass[k] / p.charge_mass,
                           100 * static_cast<double>(p.balls_per_class[k]) /
                               static_cast<double>(p.n_balls));
    out << fmt::format("charge mass: {:.6g} kg\n", p.charge_mass);
}

void print_contact(const io::CaseSpec& c, const Scene& s, const ScenePlan& p, std::ostream& out) {
    const contact::LawConfig& law = s.engine.law;
    if (law.model == ContactModel::linear)
        out << fmt::format("contact: linear, k_n = {:g} N/m, k_t = {:g} N/m, tensile \"{}\"\n",
                           law.k_n, law.k_t, name(law.tensile));
    else
        out << fmt::format("contact: Hertz-Mindlin (E, nu of the materials), tensile \"{}\"\n",
                           name(law.tensile));
    if (!s.mill || !c.charge) return;
    const auto ball = static_cast<TypeId>(c.material_index(c.charge->material));
    const auto wall = static_cast<TypeId>(c.material_index(c.mill->material));
    const Real g = s.engine.gravity.norm();
    const Real v = p.omega * 0.5 * c.mill->diameter;
    Real w = 0, i = 0;
    wall_overlaps(s, ball, wall, p.m_max, p.r_max, g, v, w, i);
    out << fmt::format("  largest ball (d = {}, {:.4g} kg) on the shell: overlap {:.3g} m "
                       "({:.3g} % of its radius) under its own weight, {:.3g} m ({:.3g} %) at "
                       "the impact speed omega R = {:.3g} m/s (undamped)\n",
                       mm(2 * p.r_max), p.m_max, w, 100 * w / p.r_max, i, 100 * i / p.r_max, v);
}

void print_wear(const io::CaseSpec& c, std::ostream& out) {
    if (!c.wear) {
        out << "wear: none (no [wear]: one DEM window)\n";
        return;
    }
    const io::WearSpec& w = *c.wear;
    std::string scaling;
    switch (w.scaling) {
    case io::WearScaling::rate:
        scaling = fmt::format("W = wear.rate = {:g} m^3/J", w.rate);
        break;
    case io::WearScaling::real_time:
        scaling = fmt::format("W = W_real T_real / T_window, wear.rate_real = {:g} m^3/J, "
                              "wear.real_time = {:g} s = {:.4g} h per step ({:.4g} h in all)",
                              w.rate_real, w.real_time, w.real_time / 3600,
                              w.real_time * static_cast<double>(w.steps) / 3600);
        break;
    case io::WearScaling::target_area_fraction:
        scaling = fmt::format("W calibrated at the first step so that the {} steps remove "
                              "wear.target_area_fraction = {:g} of the lifter cross-section",
                              w.steps, w.target_fraction);
        break;
    case io::WearScaling::target_volume_fraction:
        scaling = fmt::format("W calibrated at the first step so that the {} steps remove "
                              "wear.target_volume_fraction = {:g} of the lifter volume",
                              w.steps, w.target_fraction);
        break;
    case io::WearScaling::law:
        scaling = fmt::format(
            "wear law \"{}\" ({}): W = {:g} m^3/J of real operating time; {}", w.law->material,
            w.law->file.empty() ? std::string("inline") : w.law->file.string(), w.law->W,
            w.time == io::WearTime::fixed
                ? fmt::format("{:g} h per step", w.hours_per_step)
                : fmt::format("adaptive steps of at most {:g} mm at any node",
                              1000 * w.max_depth_per_step));
        break;
    }
    out << fmt::format("wear: {} steps (a DEM window and a profile update each); V = W (a_impact "
                       "E_impact + a_abrasion E_abrasion), a_impact = {:g}, a_abrasion = {:g}; "
                       "{}; backing height wear.y_min = {:g} m\n",
                       w.steps, w.a_impact, w.a_abrasion, scaling, w.y_min);
    if (w.scaling != io::WearScaling::real_time && w.scaling != io::WearScaling::law)
        out << "  real time per wear step: none (no wear.law); the run calibrates or takes W "
               "per window joule and predicts no life in hours\n";
    if (w.life.any()) {
        const io::LifeSpec& l = w.life;
        std::string crit;
        auto add = [&](Real v, const std::string& what) {
            if (!std::isnan(v)) crit += (crit.empty() ? "" : ", ") + what;
        };
        add(l.max_height, fmt::format("max height {:g} mm", 1000 * l.max_height));
        add(l.min_thickness,
            fmt::format("thickness {:g} mm above the backing", 1000 * l.min_thickness));
        add(l.power_drop, fmt::format("power drop {:g} %", 100 * l.power_drop));
        add(l.shoulder_drop, fmt::format("shoulder drop {:g} deg", l.shoulder_drop));
        add(l.area_fraction, fmt::format("area loss {:g} %", 100 * l.area_fraction));
        add(l.volume_fraction, fmt::format("volume loss {:g} %", 100 * l.volume_fraction));
        out << "  lifter life: the run stops at the first of: " << crit << "\n";
    }
}

} // namespace

void check_case(MPI_Comm comm, const io::CaseSpec& c, std::ostream& out) {
    const parallel::Comm pc(comm);
    const int rank = pc.rank(), ranks = pc.size();
    // The scale first: counted, not built; a case that cannot fit stops here (InputError).
    const ScaleCheck sc = check_scale(comm, c);
    const ScenePlan& p = sc.plan;
    if (rank == 0) {
        out << fmt::format("case: {}\n", c.source.string());
        if (!c.title.empty()) out << fmt::format("title: {}\n", c.title);
        out << fmt::format("kind: {}\n", c.is_mill() ? "mill" : "generic scene");
        out << scale_summary(sc);
        out.flush();
    }

    // Then the scene, as a run builds it (this rank's part of the charge): every check.
    const auto t0 = std::chrono::steady_clock::now();
    const Scene s = build_scene(c, scene_part(comm));
    const double setup =
        pc.max(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const std::int64_t own_max = pc.max(static_cast<std::int64_t>(s.particles.size()));
    std::int64_t bed = 0;
    const double rate = pc.min(bed_rate(c, s, p, own_max, bed));
    if (rank != 0) return;

    out << fmt::format("particles: {}\n", s.n_particles);
    if (s.mill) {
        print_mill(c, p, out);
        print_charge(c, p, out);
        for (const std::string& note : s.notes) out << note << "\n";
    }
    print_contact(c, s, p, out);
    out << fmt::format("dt: {:.6g} s\n", s.engine.dt);
    out << fmt::format("critical dt scale: {:.6g} s ({}; dt limit {:.6g} s)\n", s.dt_scale,
                       s.engine.law.model == ContactModel::linear ? "2 sqrt(m_min/k_n)"
                                                                  : "Hertz contact time",
                       0.5 * s.dt_scale);
    if (s.mill) {
        out << fmt::format("steps per revolution: {}\n", s.steps_per_revolution);
        out << fmt::format("steps: {} settle + {} record per window, {} window(s): {} in all\n",
                           s.settle_steps, s.record_steps, p.windows, p.steps);
        print_wear(c, out);
    } else {
        out << fmt::format("steps: {}\n", s.steps);
    }
    const MemoryPlan& m = sc.memory;
    out << fmt::format("memory estimate: {} per rank at its peak (+-{:.0f} %), {} on this host "
                       "({} of {} rank(s)); the host allows {} ({})\n",
                       bytes_text(m.peak), 100 * m.uncertainty, bytes_text(m.host), m.ranks_on_host,
                       m.ranks, bytes_text(sc.host.limit), sc.host.limit_source);
    // the slowest rank sets the pace: its own balls (the largest part) and their ghosts at the
    // slowest rate
    const double held = static_cast<double>(own_max) * (1 + m.ghosts_per_own);
    const double work = held * static_cast<double>(p.steps);
    const double t = work / rate * run_time_factor;
    out << fmt::format("speed here: {:.3g} particle-steps/s per rank (the slowest of {} rank(s), "
                       "each timing 200 steps of a dense bed of {} of the case's smallest "
                       "balls)\n",
                       rate, ranks, bed);
    if (s.mill)
        out << fmt::format("estimated time per revolution: {}\n",
                           duration_text(held * static_cast<double>(s.steps_per_revolution) / rate *
                                         run_time_factor));
    out << fmt::format("estimated run time: {} ({:.4g} s) on {} rank(s), every window and wear "
                       "step, likely {} to {} (the model's spread over the cases in cases/), "
                       "plus {:.3g} s to build the scene\n",
                       duration_text(t), t, ranks, duration_text(t * run_time_low),
                       duration_text(t * run_time_high), setup);
    if (ranks > 1 && p.z_span / ranks < p.cutoff)
        out << fmt::format("warning: {} slabs of {:.3g} m are thinner than the interaction "
                           "cutoff {:.3g} m: every rank holds most balls as ghosts, the run is "
                           "slower than on fewer ranks and the estimate does not hold (the "
                           "Lethabo slice on 2 ranks took 8 times it); use at most {}\n",
                           ranks, p.z_span / ranks, p.cutoff,
                           std::max(1, static_cast<int>(p.z_span / p.cutoff)));
    for (const auto& w : p.warnings) out << "warning: " << w << "\n";
}

} // namespace mw::sim
