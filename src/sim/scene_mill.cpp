// Mill scenes: shell, end walls and lifters from the case, the ball charge, the speed and the
// step counts of the settle and record windows (docs/physics.md §1, §3; docs/case-reference.md).
#include "millwear/charge/charge.hpp"
#include "millwear/core/error.hpp"
#include "millwear/geometry/mesh_io.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/liner/profile_ops.hpp"
#include "millwear/parallel/slab_decomposition.hpp"
#include "millwear/sim/lifters.hpp"

#include <fmt/format.h>

#include "scene_detail.hpp"
#include <algorithm>
#include <cmath>
#include <optional>

namespace mw::sim {
namespace {

Real largest_diameter(const io::CaseSpec& c) {
    Real d = 0;
    if (c.charge)
        for (const auto& s : c.charge->sizes) d = std::max(d, s.diameter);
    return d;
}

/// [[lifters.kinds]]: the lifters' volume (each lifter its kind's) as read and after the
/// operators, and one note per kind (its lifters, stages and age).
void record_kinds(const io::CaseSpec& c, const liner::MillLiner& liner, Scene& s) {
    const Real R = liner.radius();
    const std::vector<LifterSource> kinds = kind_sources(c);
    LinerRecord& r = s.liner;
    r.lifter_volume = r.lifter_volume_as_read = 0;
    for (int k = 0; k < liner.n_lifters(); ++k) {
        const auto q = static_cast<std::size_t>(liner.kind_of(k));
        r.lifter_volume += liner::lifter_volume(liner.grid(liner.kind_of(k)), R);
        r.lifter_volume_as_read += liner::lifter_volume(lifter_grid(c, kinds[q].stages.front()), R);
    }
    for (std::size_t q = 0; q < kinds.size(); ++q) {
        const LifterSource& src = kinds[q];
        const std::vector<int> members = liner.lifters_of_kind(static_cast<int>(q));
        std::string list;
        for (const int k : members) list += fmt::format("{}{}", list.empty() ? "" : ", ", k);
        std::string stages;
        for (const LifterStage& st : src.stages) stages += "; " + st.label;
        s.notes.push_back(fmt::format(
            "lifter kind {} ({} lifters: {}){}: max height {:.6g} m, cross-section above the "
            "shell {:.6g} m^2{}",
            q, members.size(), list.empty() ? "none" : list, stages,
            stage_max_height(src.stages.back()), stage_area(src.stages.back(), R),
            src.stored ? fmt::format(", starting age {} h", src.stored->service_hours) : ""));
    }
}

/// Records where the lifters came from (lifters.from, operators) and their volume.
void record_lifters(const io::CaseSpec& c, const LifterSource& src, const liner::MillLiner& liner,
                    Scene& s) {
    const Real R = liner.radius(), N = static_cast<Real>(liner.n_lifters());
    LinerRecord& r = s.liner;
    if (!c.lifters->kinds.empty()) {
        record_kinds(c, liner, s);
    } else {
        r.lifter_volume = N * liner::lifter_volume(liner.grid(), R);
        r.lifter_volume_as_read =
            src.stages.size() > 1 ? N * liner::lifter_volume(lifter_grid(c, src.stages.front()), R)
                                  : r.lifter_volume;
    }
    if (src.stored) {
        r.lifters_from = c.lifters->from->text;
        r.from_step = src.stored->step;
        r.start_service_hours = src.stored->service_hours;
        s.notes.push_back(fmt::format(
            "lifters from {} (/wear/step_{:03} of {} steps, {} x {} nodes), starting age {} h{}",
            r.lifters_from, r.from_step, src.stored->steps, src.stored->table.s.size(),
            src.stored->table.z.size(), r.start_service_hours,
            src.stored->service_hours_given ? "" : " (the file has no service hours)"));
    }
    for (std::size_t k = 1; k < src.stages.size(); ++k) {
        const LifterStage &a = src.stages[k - 1], &b = src.stages[k];
        r.operators.push_back(b.label);
        s.notes.push_back(fmt::format(
            "{}{}: max height {:.6g} -> {:.6g} m, cross-section above the shell {:.6g} -> "
            "{:.6g} m^2",
            b.label, b.tilt_deg != 0 ? fmt::format(" (tilt {:.4g} deg)", b.tilt_deg) : "",
            stage_max_height(a), stage_max_height(b), stage_area(a, R), stage_area(b, R)));
    }
}

std::int64_t total_balls(const charge::ChargeRequest& req, const charge::MillSpace& space) {
    std::int64_t n = 0;
    for (const std::int64_t k : charge::balls_for_filling(req, space)) n += k;
    return n;
}

/// charge.filling: with charge.hold_filling, J of the free volume pi R^2 L - lifter volume (the
/// count follows the lifters); without, J of pi R^2 L. Records both counts.
void hold_filling(const io::CaseSpec& c, const LifterSource* src, const charge::MillSpace& space,
                  charge::ChargeRequest& req, Scene& s) {
    LinerRecord& r = s.liner;
    const io::ChargeSpec& ch = *c.charge;
    r.hold_filling = ch.hold_filling;
    r.filling = *ch.filling;
    r.shell_volume = pi * space.radius * space.radius * space.length;
    r.balls_of_shell_volume = total_balls(req, space);
    if (!ch.hold_filling) return;
    charge::ChargeRequest q = req;
    const std::int64_t n_shell = r.balls_of_shell_volume;
    req.filling = charge::shell_filling_for_free_volume(r.filling, space, r.lifter_volume);
    const std::int64_t n = total_balls(req, space);
    auto change = [](std::int64_t a, std::int64_t b) {
        return fmt::format("{:+d} balls ({:+.3g} %)", a - b,
                           100.0 * static_cast<Real>(a - b) / static_cast<Real>(b));
    };
    std::string line = fmt::format(
        "charge held at J = {} of the free volume {:.6g} m^3 (pi R^2 L {:.6g} m^3 less the "
        "lifters' {:.6g} m^3): {} balls, {} against J of pi R^2 L ({} balls)",
        r.filling, r.shell_volume - r.lifter_volume, r.shell_volume, r.lifter_volume, n,
        change(n, n_shell), n_shell);
    if (src && src->stages.size() > 1) {
        q.filling =
            charge::shell_filling_for_free_volume(r.filling, space, r.lifter_volume_as_read);
        r.balls_as_read = total_balls(q, space);
        line += fmt::format("; the operators changed the lifters' volume by {:+.6g} m^3 and the "
                            "charge by {}",
                            r.lifter_volume - r.lifter_volume_as_read, change(n, r.balls_as_read));
    }
    s.notes.push_back(line);
}

} // namespace

Real mill_rpm(const io::CaseSpec& c, Real* critical_rpm) {
    const io::MillSpec& m = *c.mill;
    const Real d_c = m.speed.critical_diameter == io::CriticalDiameter::shell
                         ? m.diameter
                         : m.diameter - largest_diameter(c);
    const Real n_c = 42.3 / std::sqrt(d_c); // docs/physics.md §1
    if (critical_rpm) *critical_rpm = n_c;
    return m.speed.rpm ? *m.speed.rpm : *m.speed.fraction_critical * n_c;
}

namespace {

/// The liner of a mill case with the lifters of `lifters` (absent: a smooth shell).
liner::MillLiner mill_liner_with(const io::CaseSpec& c, const LifterSource* lifters) {
    const std::string file = c.source.string();
    const io::MillSpec& mill = *c.mill;
    const Real R = 0.5 * mill.diameter, L = mill.length;
    liner::MillConfig mc;
    mc.radius = R;
    mc.length = L;
    mc.n_lifters = c.lifters ? static_cast<int>(c.lifters->count) : 0;
    mc.theta0_deg = c.lifters ? c.lifters->angle_offset_deg : 0.0;
    mc.shell_material = static_cast<TypeId>(c.material_index(mill.material));
    mc.end_wall_material = static_cast<TypeId>(
        c.material_index(mill.end_wall_material.empty() ? mill.material : mill.end_wall_material));
    mc.lifter_material = mc.shell_material;
    if (c.lifters && !c.lifters->material.empty())
        mc.lifter_material = static_cast<TypeId>(c.material_index(c.lifters->material));
    mc.clearance = largest_diameter(c);
    mc.smooth_fold_deg = c.contact.smooth_fold_deg;
    mc.source = file;
    auto with_lifters = [&] {
        if (c.lifters->kinds.empty())
            return liner::MillLiner(mc, lifter_grid(c, lifters->stages.back()));
        std::vector<liner::LifterGrid> grids;
        for (const LifterSource& k : kind_sources(c))
            grids.push_back(lifter_grid(c, k.stages.back()));
        std::vector<int> pattern;
        for (const std::int64_t q : c.lifters->pattern) pattern.push_back(static_cast<int>(q));
        return liner::MillLiner(mc, std::move(grids), std::move(pattern));
    };
    liner::MillLiner liner = lifters ? with_lifters() : liner::MillLiner(mc);
    for (std::size_t k = 0; k < c.walls.size(); ++k) {
        const auto& w = c.walls[k];
        if (w.type != io::WallType::mesh)
            throw InputError(file, fmt::format("walls.{}.type", k),
                             "a mill case takes static walls as meshes (type = \"mesh\"); the "
                             "shell and end walls are built from [mill]");
        const geometry::SurfaceMesh raw = geometry::read_mesh(w.file.string());
        std::vector<Real> v = raw.vertices();
        for (std::size_t q = 0; q < v.size(); ++q) v[q] = w.scale * v[q] + w.offset[q % 3];
        liner.add_static_mesh(geometry::SurfaceMesh(std::move(v), raw.triangles(),
                                                    c.contact.smooth_fold_deg * pi / 180),
                              static_cast<TypeId>(c.material_index(w.material)));
    }
    return liner;
}

} // namespace

std::optional<LifterSource> mill_lifters(const io::CaseSpec& c) {
    if (c.lifters && c.lifters->count > 0) return lifter_source(c);
    return std::nullopt;
}

liner::MillLiner build_mill_liner(const io::CaseSpec& c) {
    const std::optional<LifterSource> lifters = mill_lifters(c);
    return mill_liner_with(c, lifters ? &*lifters : nullptr);
}

MillSetup mill_setup(const io::CaseSpec& c, Scene& s) {
    const std::optional<LifterSource> lifters = mill_lifters(c);
    MillSetup m{mill_liner_with(c, lifters ? &*lifters : nullptr), charge_request(c), {}};
    if (lifters) record_lifters(c, *lifters, m.liner, s);
    m.space = charge::MillSpace{0.5 * c.mill->diameter, c.mill->length, m.liner.wall_free_radius()};
    if (c.charge->filling) hold_filling(c, lifters ? &*lifters : nullptr, m.space, m.request, s);
    return m;
}

charge::ChargeRequest charge_request(const io::CaseSpec& c) {
    const io::ChargeSpec& ch = *c.charge;
    charge::ChargeRequest req;
    for (const auto& sc : ch.sizes) req.sizes.push_back({sc.diameter, sc.fraction});
    req.basis = ch.fraction_by == io::FractionBasis::mass ? charge::FractionBasis::mass
                                                          : charge::FractionBasis::number;
    req.filling = ch.filling.value_or(0.0);
    req.porosity = ch.porosity;
    req.count = ch.count.value_or(0);
    req.seed = ch.seed;
    return req;
}

void mill_timing(const io::CaseSpec& c, Scene& s, Real r_min) {
    const Real R = 0.5 * c.mill->diameter;
    s.rpm = mill_rpm(c, &s.critical_rpm);
    s.omega = 2 * pi * s.rpm / 60.0;
    s.revolution_time = 60.0 / s.rpm;
    // Hertz: the contact time at the shell's tip speed (at least 1 m/s) of the pairs that can
    // meet: the smallest ball with another and with the walls (shell, end walls, lifters and
    // static meshes)
    const io::MillSpec& mill = *c.mill;
    const auto shell = static_cast<TypeId>(c.material_index(mill.material));
    std::vector<TypeId> wall_materials{
        shell, static_cast<TypeId>(c.material_index(
                   mill.end_wall_material.empty() ? mill.material : mill.end_wall_material))};
    if (c.lifters && c.lifters->count > 0)
        wall_materials.push_back(c.lifters->material.empty()
                                     ? shell
                                     : static_cast<TypeId>(c.material_index(c.lifters->material)));
    for (const auto& w : c.walls)
        wall_materials.push_back(static_cast<TypeId>(c.material_index(w.material)));
    const contact::BallSize smallest{static_cast<TypeId>(c.material_index(c.charge->material)),
                                     s.m_min, r_min};
    choose_time_step(c, s, std::span(&smallest, 1), wall_materials, std::max(1.0, s.omega * R));
    const Real dt = s.engine.dt;
    s.steps_per_revolution = static_cast<std::int64_t>(std::llround(s.revolution_time / dt));
    const io::RunSpec& run = *c.run;
    s.settle_steps =
        static_cast<std::int64_t>(std::llround(run.settle_revolutions * s.revolution_time / dt));
    s.record_steps =
        static_cast<std::int64_t>(std::llround(run.record_revolutions * s.revolution_time / dt));
}

Scene build_mill_scene(const io::CaseSpec& c, ScenePart part) {
    Scene s;
    s.mill = true;
    const std::string file = c.source.string();
    engine_settings(c, s);
    const Real L = c.mill->length;
    if (!c.charge) throw InputError(file, "charge", "a mill case needs a [charge]");
    MillSetup setup = mill_setup(c, s);
    liner::MillLiner& liner = setup.liner;
    const charge::ChargeRequest& req = setup.request;
    const charge::MillSpace& space = setup.space;

    // ---- charge ------------------------------------------------------------------------
    const io::ChargeSpec& ch = *c.charge;
    std::vector<charge::Ball> balls = charge::place(req, space);
    if (liner.static_walls().n_meshes() > 0) {
        // the charge is placed in the mill's free space; a static mesh cutting into that bed
        // would start the run with deep overlaps
        for (const auto& b : balls) {
            bool hit = false;
            liner.static_walls().for_each_contact(
                b.position, b.radius, [&](const geometry::WallContact&) { hit = true; });
            if (hit)
                throw InputError(file, "walls",
                                 fmt::format("a static mesh overlaps the initial charge (a ball "
                                             "at ({:.4g}, {:.4g}, {:.4g}) m); move the mesh "
                                             "(walls.N.offset) out of the lower part of the "
                                             "mill or lower charge.filling",
                                             b.position.x(), b.position.y(), b.position.z()));
        }
    }
    const auto mat = static_cast<TypeId>(c.material_index(ch.material));
    const Real rho = s.engine.law.materials[mat].density;
    s.class_diameters.clear();
    for (const auto& sc : ch.sizes) s.class_diameters.push_back(sc.diameter);
    s.engine.book.ball_classes = s.class_diameters; // ball wear per size class (App. L)
    s.balls_per_class.assign(ch.sizes.size(), 0);
    s.m_min = std::numeric_limits<Real>::infinity();
    Real r_min = std::numeric_limits<Real>::infinity();
    // Only this rank's part (ScenePart): the whole list would be 88 B a ball on every rank, the
    // largest allocation of a run's set-up (docs/performance.md §5). The
    // slabs are the engine's first ones (the same z_min, z_max below).
    s.engine.z_min = 0;
    s.engine.z_max = L;
    s.partial = part.size > 1;
    const std::vector<Real> slabs =
        parallel::SlabDecomposition::equal_bounds(s.engine.z_min, s.engine.z_max, part.size);
    const auto keep = [&](const charge::Ball& b) {
        return !s.partial ||
               parallel::SlabDecomposition::owner_in(slabs, b.position.z()) == part.rank;
    };
    // reserved: grown by doubling, the list would hold up to 2x its balls, and 3x while copied
    const auto n_keep = static_cast<std::size_t>(std::count_if(balls.begin(), balls.end(), keep));
    s.particles.reserve(n_keep);
    if (s.partial) s.particle_ids.reserve(n_keep);
    for (std::size_t k = 0; k < balls.size(); ++k) {
        const charge::Ball& b = balls[k];
        if (keep(b)) {
            s.particles.push_back({b.position, Vec3::Zero(), Vec3::Zero(), b.radius, mat});
            if (s.partial) s.particle_ids.push_back(static_cast<GlobalId>(k));
        }
        ++s.balls_per_class[static_cast<std::size_t>(b.size_class)];
        const Real m = ball_mass(rho, b.radius);
        s.charge_mass += m;
        s.m_min = std::min(s.m_min, m);
        r_min = std::min(r_min, b.radius);
    }
    if (balls.empty()) throw InputError(file, "charge", "the charge has no balls");
    s.n_particles = static_cast<std::int64_t>(balls.size());
    std::vector<charge::Ball>().swap(balls); // 40 B a ball, not held through the rest

    // ---- speed and time ----------------------------------------------------------------
    mill_timing(c, s, r_min);

    s.walls = Walls(MillWalls{std::move(liner), s.omega, 0.0});
    return s;
}

} // namespace mw::sim
