// What a case builds, counted before anything that grows with the balls is allocated: the ball
// counts, time step and steps (the functions build_scene uses), the lifters as the liner builds
// them, a memory model of the run and the host's memory (docs/case-reference.md, "Scale").
#include "millwear/charge/charge.hpp"
#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/scene.hpp"

#include <fmt/format.h>

#include "scene_detail.hpp"
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>
#include <sys/resource.h>
#include <unistd.h>

namespace mw::sim {
namespace {

constexpr Real inf = std::numeric_limits<Real>::infinity();

// ---- memory model (docs/case-reference.md, "Scale"; measured, see there) ---------------------
/// Per process, beside its balls: the program, MPI, HDF5, the liner [B] (docs/performance.md
/// §5: "the 22 MB a process carries beside its balls").
constexpr double fixed_bytes_per_rank = 22.0e6;
/// The charge generator's hashed cell grids, per ball of the whole charge [B]: `millwear check`
/// (which places the charge and makes the particle list, 40 + 88 B a ball) peaked 185 B a ball
/// higher per added ball from 5e5 to 1e6 balls.
constexpr double placement_grid_bytes_per_ball = 57.0;
/// Engine per ball a rank holds (its own and its ghosts) at the landing of a fresh charge, the
/// peak of a run: particle fields, pair lists, contacts [B]. docs/performance.md §5: the landing
/// Lethabo charge (183,684 balls) peaked at 632.5 B per own ball on 2 ranks and 963.5 B on 4,
/// 390 and 483 B beside the 22 MB of each process.
constexpr double engine_bytes_per_ball = 480.0;
/// A case with [wear] loads the PETSc/TAO plug-in at its first profile update (docs/wear.md §3):
/// the wear runs of bench/results/check_estimate.csv peaked 27-30 MB above the others [B].
constexpr double wear_plugin_bytes_per_rank = 30.0e6;
/// The model against those peaks and the runs of docs/case-reference.md, "Scale".
constexpr double memory_uncertainty = 0.25;

// ---- time before the scene is built: the rates runs of the cases in cases/ reached -----------
/// Particle-steps per second and rank of the slowest and fastest of those runs: 1.7e6 to 4.5e6
/// on a loaded 2-core AMD EPYC VM (bench/results/check_estimate.csv, check_tumbling.csv,
/// 2026-12-25), 1.8e7 on it unloaded (bench/results/scaling.csv, long Moys mill, 2026-12-21).
/// `millwear check` times the machine it runs on.
constexpr double reference_rate_low = 1.5e6;
constexpr double reference_rate_high = 2.0e7;

std::string shape_source(const io::LifterSpec& l) {
    if (l.shape)
        return l.shape->type == io::ShapeType::rectangle ? "rectangle shape ([lifters.shape])"
                                                         : "trapezoid shape ([lifters.shape])";
    std::string src;
    if (l.from)
        src = fmt::format("stored wear step {} (lifters.from)", l.from->text);
    else if (l.profile)
        src = fmt::format("profile {} (lifters.profile)", l.profile->string());
    else
        src = fmt::format("height grid {} (lifters.height_grid)", l.height_grid->string());
    if (!l.operators.empty())
        src += fmt::format(", then {} operator(s) (lifters.operators)", l.operators.size());
    return src;
}

/// Angle to the shell [deg] of the straight piece from (s0, h0) up to (s1, h1); 90 when the
/// profile starts above the shell (the liner closes it with a radial flank).
Real face_angle(Real s0, Real h0, Real s1, Real h1, Real height) {
    if (h0 > 1e-6 * height) return 90.0;
    return std::atan2(h1 - h0, std::abs(s1 - s0)) * 180.0 / pi;
}

LifterSummary summarise_lifters(const io::CaseSpec& c, const liner::LifterGrid& g,
                                std::vector<std::string>& warnings) {
    const io::LifterSpec& l = *c.lifters;
    LifterSummary s;
    s.count = static_cast<int>(l.count);
    s.source = shape_source(l);
    const int n = g.n(), m = g.m();
    s.cells_around = n;
    s.cells_along = m;
    Real h_max = 0;
    for (Real h : g.h0) h_max = std::max(h_max, h);
    s.height = h_max;
    s.base_width = g.s_nodes.back() - g.s_nodes.front();
    s.cell_min = inf;
    for (int i = 0; i < n; ++i) {
        const Real ds =
            g.s_nodes[static_cast<std::size_t>(i) + 1] - g.s_nodes[static_cast<std::size_t>(i)];
        s.cell_min = std::min(s.cell_min, ds);
        s.cell_max = std::max(s.cell_max, ds);
    }
    if (l.shape) {
        s.front_angle_deg = l.shape->front_angle_deg;
        s.back_angle_deg = l.shape->back_angle_deg;
    } else {
        // the z-averaged profile's first and last pieces
        auto mean_h = [&](int i) {
            Real h = 0;
            for (int j = 0; j <= m; ++j) h += g.h0[g.index(i, j)];
            return h / (m + 1);
        };
        s.front_angle_deg = face_angle(g.s_nodes[0], mean_h(0), g.s_nodes[1], mean_h(1), h_max);
        s.back_angle_deg =
            face_angle(g.s_nodes[static_cast<std::size_t>(n)], mean_h(n),
                       g.s_nodes[static_cast<std::size_t>(n) - 1], mean_h(n - 1), h_max);
    }
    if (l.height_grid || l.from || !l.segments)
        s.spacing = "the profile's own nodes";
    else
        s.spacing = l.cell_spacing == io::CellSpacing::uniform ? "uniform" : "cosine-graded";

    // Units: a lifter a thousandth of the usual size (a file in mm under s_m, h_m) still builds.
    const Real D = c.mill->diameter;
    const Real ratio = std::max(s.height, s.base_width) / D;
    if (ratio < 2e-3) {
        const std::string key = l.shape     ? "lifters.shape"
                                : l.from    ? "lifters.from"
                                : l.profile ? "lifters.profile"
                                            : "lifters.height_grid";
        warnings.push_back(fmt::format(
            "{}: the lifters are {:.3g} mm high and {:.3g} mm wide in a mill of D = {:.4g} m "
            "(D / {:.0f}); lifters are usually 1/100 to 1/10 of D: are the units right (a file "
            "in mm with columns s_m,h_m is 1000 times too small)?",
            key, 1e3 * s.height, 1e3 * s.base_width, D, D / std::max(s.height, s.base_width)));
    }
    return s;
}

ScenePlan plan_mill(const io::CaseSpec& c) {
    const std::string file = c.source.string();
    ScenePlan p;
    p.mill = true;
    if (!c.charge) throw InputError(file, "charge", "a mill case needs a [charge]");
    const io::ChargeSpec& ch = *c.charge;
    // The liner is small (one lifter's mesh and the static meshes): build it, as the run does,
    // for the free radius the charge must stay inside, the lifters' numbers and the filling
    // held on the free volume (charge.hold_filling).
    Scene s;
    const MillSetup setup = mill_setup(c, s);
    const liner::MillLiner& liner = setup.liner;
    const Real R = 0.5 * c.mill->diameter, L = c.mill->length;
    const charge::ChargeRequest& req = setup.request;
    const charge::MillSpace& space = setup.space;
    p.balls_per_class = charge::balls_for_filling(req, space);
    p.n_balls =
        std::accumulate(p.balls_per_class.begin(), p.balls_per_class.end(), std::int64_t{0});
    if (p.n_balls > std::numeric_limits<std::int32_t>::max())
        throw InputError(file, ch.count ? "charge.count" : "charge.filling",
                         fmt::format("{} balls is more than the charge generator handles "
                                     "(2^31 - 1 = 2,147,483,647)",
                                     p.n_balls));
    if (p.n_balls == 0) throw InputError(file, "charge", "the charge has no balls");

    engine_settings(c, s);
    p.density =
        s.engine.law.materials[static_cast<std::size_t>(c.material_index(ch.material))].density;
    p.r_min = inf;
    p.m_min = inf;
    Real solid = 0;
    for (std::size_t k = 0; k < ch.sizes.size(); ++k) {
        const Real d = ch.sizes[k].diameter;
        const Real r = d / 2; // as the placed balls' radius, and their mass as build_scene's
        const Real m = ball_mass(p.density, r);
        p.class_diameters.push_back(d);
        p.class_mass.push_back(m * static_cast<Real>(p.balls_per_class[k]));
        p.charge_mass += p.class_mass.back();
        solid += pi * d * d * d / 6.0 * static_cast<Real>(p.balls_per_class[k]);
        if (p.balls_per_class[k] == 0) continue; // a class without balls sets no scale
        p.r_min = std::min(p.r_min, 0.5 * d);
        p.m_min = std::min(p.m_min, m);
        p.r_max = std::max(p.r_max, 0.5 * d);
        p.m_max = std::max(p.m_max, m);
    }
    p.porosity = ch.porosity;
    p.filling = solid / ((1 - ch.porosity) * pi * R * R * L);
    s.m_min = p.m_min;
    mill_timing(c, s, p.r_min);
    p.dt = s.engine.dt;
    p.dt_scale = s.dt_scale;
    p.rpm = s.rpm;
    p.critical_rpm = s.critical_rpm;
    p.omega = s.omega;
    p.revolution_time = s.revolution_time;
    p.critical_diameter = std::pow(42.3 / s.critical_rpm, 2);
    p.steps_per_revolution = s.steps_per_revolution;
    p.settle_steps = s.settle_steps;
    p.record_steps = s.record_steps;
    p.windows = c.wear ? c.wear->steps : 1;
    p.wear = c.wear.has_value();
    p.steps = (p.settle_steps + p.record_steps) * p.windows;
    p.cutoff = 2 * p.r_max + s.engine.skin; // as the engine
    p.z_span = L;
    if (c.lifters && c.lifters->count > 0)
        p.lifters = summarise_lifters(c, liner.grid(), p.warnings);
    return p;
}

ScenePlan plan_generic(const io::CaseSpec& c) {
    // explicit particles only: the scene is as small as the file
    const Scene s = build_generic_scene(c);
    ScenePlan p;
    p.n_balls = s.n_particles;
    p.r_min = inf;
    p.m_min = s.m_min;
    for (const auto& q : s.particles) {
        p.r_min = std::min(p.r_min, q.radius);
        p.r_max = std::max(p.r_max, q.radius);
        const Real m = ball_mass(s.engine.law.materials[q.material].density, q.radius);
        p.m_max = std::max(p.m_max, m);
        p.charge_mass += m;
    }
    p.dt = s.engine.dt;
    p.dt_scale = s.dt_scale;
    p.steps = s.steps;
    p.cutoff = 2 * p.r_max + s.engine.skin;
    p.z_span = s.engine.z_max - s.engine.z_min;
    return p;
}

double read_number_file(const char* path) {
    std::ifstream f(path);
    std::string v;
    if (!(f >> v) || v == "max") return inf;
    try {
        return std::stod(v);
    } catch (const std::exception&) {
        return inf;
    }
}

} // namespace

std::string bytes_text(double b) {
    constexpr double k = 1024.0;
    if (b >= k * k * k * k) return fmt::format("{:.3g} TiB", b / (k * k * k * k));
    if (b >= k * k * k) return fmt::format("{:.3g} GiB", b / (k * k * k));
    if (b >= k * k) return fmt::format("{:.3g} MiB", b / (k * k));
    return fmt::format("{:.3g} KiB", b / k);
}

std::string duration_text(double s) {
    if (!std::isfinite(s)) return "?";
    if (s < 120) return fmt::format("{:.3g} s", s);
    if (s < 2 * 3600) return fmt::format("{:.3g} min", s / 60);
    if (s < 2 * 86400) return fmt::format("{:.3g} h", s / 3600);
    return fmt::format("{:.3g} days", s / 86400);
}

ScenePlan plan_scene(const io::CaseSpec& c) {
    return c.is_mill() ? plan_mill(c) : plan_generic(c);
}

HostMemory host_memory() {
    HostMemory h;
    std::ifstream f("/proc/meminfo");
    std::string key;
    double kb = 0;
    std::string unit;
    while (f >> key >> kb >> unit) {
        if (key == "MemTotal:") h.total = kb * 1024.0;
        if (key == "MemAvailable:") h.available = kb * 1024.0;
    }
    if (h.total <= 0) { // no /proc: the POSIX count of pages
        h.total = static_cast<double>(sysconf(_SC_PHYS_PAGES)) *
                  static_cast<double>(sysconf(_SC_PAGESIZE));
        h.available = h.total;
    }
    h.limit = h.total;
    h.limit_source = "MemTotal, /proc/meminfo";
    const double v2 = read_number_file("/sys/fs/cgroup/memory.max");
    const double v1 = read_number_file("/sys/fs/cgroup/memory/memory.limit_in_bytes");
    if (v2 < h.limit) {
        h.limit = v2;
        h.limit_source = "cgroup limit, /sys/fs/cgroup/memory.max";
    }
    if (v1 < h.limit) {
        h.limit = v1;
        h.limit_source = "cgroup limit, /sys/fs/cgroup/memory/memory.limit_in_bytes";
    }
    rlimit as{};
    if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY &&
        static_cast<double>(as.rlim_cur) < h.limit) {
        h.limit = static_cast<double>(as.rlim_cur);
        h.limit_source = "ulimit -v (RLIMIT_AS) of this process";
    }
    char name[256] = {};
    if (gethostname(name, sizeof(name) - 1) == 0) h.host = name;
    return h;
}

MemoryPlan plan_memory(const ScenePlan& p, int ranks, int ranks_on_host) {
    MemoryPlan m;
    m.ranks = std::max(1, ranks);
    m.ranks_on_host = std::max(1, ranks_on_host);
    m.uncertainty = memory_uncertainty;
    const double n = static_cast<double>(p.n_balls);
    const double own = n / m.ranks;
    // Ghosts: a layer of the cutoff on each inner face of a slab (the middle slabs have two).
    double ghosts = 0;
    if (m.ranks > 1 && p.z_span > 0) {
        const double slab = p.z_span / m.ranks;
        ghosts = own * std::min(2.0 * p.cutoff / slab, static_cast<double>(m.ranks - 1));
    }
    m.fixed = fixed_bytes_per_rank + (p.wear ? wear_plugin_bytes_per_rank : 0.0);
    // Every rank places the whole charge (40 B a ball and the generator's grids), and keeps the
    // particle list of its own balls (with their ids on several ranks).
    const double per_own_init =
        static_cast<double>(sizeof(ParticleInit)) + (m.ranks > 1 ? sizeof(GlobalId) : 0.0);
    m.setup =
        p.mill ? n * (static_cast<double>(sizeof(charge::Ball)) + placement_grid_bytes_per_ball) +
                     own * per_own_init
               : own * per_own_init;
    m.ghosts_per_own = own > 0 ? ghosts / own : 0.0;
    m.engine = (own + ghosts) * engine_bytes_per_ball;
    m.peak = m.fixed + std::max(m.setup, m.engine);
    m.host = m.peak * m.ranks_on_host;
    return m;
}

ScaleCheck check_scale(MPI_Comm comm, const io::CaseSpec& c) {
    ScaleCheck s;
    const parallel::Comm pc(comm);
    const int ranks = pc.size(), on_host = pc.ranks_on_host();
    s.plan = plan_scene(c);
    s.host = host_memory();
    s.memory = plan_memory(s.plan, ranks, on_host);
    // every rank decides from its own host; all refuse together if one host cannot hold its part
    const int fits = s.memory.host <= s.host.limit ? 1 : 0;
    if (pc.min(fits) == 1) return s;
    // the message of the first rank that does not fit, on every rank: that rank's host
    const int worst = pc.min(fits ? ranks : pc.rank());
    s.host.limit = pc.broadcast(s.host.limit, worst);
    s.memory.host = pc.broadcast(s.memory.host, worst);
    s.memory.ranks_on_host = pc.broadcast(s.memory.ranks_on_host, worst);
    s.host.limit_source = pc.broadcast_string(s.host.limit_source, worst);
    s.host.host = pc.broadcast_string(s.host.host, worst);
    const std::string file = c.source.string();
    const ScenePlan& p = s.plan;
    std::string key = "charge";
    std::string what;
    if (c.charge) {
        key = c.charge->count ? "charge.count" : "charge.filling";
        std::size_t smallest = 0;
        for (std::size_t k = 0; k < p.class_diameters.size(); ++k)
            if (p.class_diameters[k] < p.class_diameters[smallest]) smallest = k;
        what = fmt::format(" ({} = {:g}, smallest balls charge.sizes.{}.diameter = {:g} m)", key,
                           c.charge->count ? static_cast<double>(*c.charge->count)
                                           : *c.charge->filling,
                           smallest, p.class_diameters[smallest]);
    } else {
        key = "particles";
    }
    const MemoryPlan& m = s.memory;
    throw InputError(
        file, key,
        fmt::format("{} balls{} need about {} on one host ({} rank(s) there of {}, each {} "
                    "beside its balls, the charge placed on every rank at {:.0f} B a ball, "
                    "{:.0f} B a ball while running; +-{:.0f} %), more than the {} host {} allows "
                    "({}); use fewer or larger balls, or more hosts",
                    p.n_balls, what, bytes_text(m.host), m.ranks_on_host, m.ranks,
                    bytes_text(m.fixed),
                    static_cast<double>(sizeof(charge::Ball)) + placement_grid_bytes_per_ball,
                    engine_bytes_per_ball, 100 * m.uncertainty, bytes_text(s.host.limit),
                    s.host.host, s.host.limit_source));
}

std::string scale_summary(const ScaleCheck& s) {
    const ScenePlan& p = s.plan;
    const MemoryPlan& m = s.memory;
    std::ostringstream o;
    const double work = static_cast<double>(p.n_balls) * (1 + m.ghosts_per_own) / m.ranks *
                        static_cast<double>(p.steps);
    o << fmt::format("{} balls, {} steps ({} window(s)), {:.3g} particle-steps per rank\n",
                     p.n_balls, p.steps, p.windows, work);
    o << fmt::format("time: about {} to {} on {} rank(s) at the {:.2g} to {:.2g} particle-steps/s "
                     "per rank that the cases in cases/ ran at (`millwear check` times this "
                     "machine)\n",
                     duration_text(work / reference_rate_high),
                     duration_text(work / reference_rate_low), m.ranks, reference_rate_low,
                     reference_rate_high);
    o << fmt::format("memory: about {} per rank at its peak, {} on this host ({} rank(s) of {}; "
                     "+-{:.0f} %); the host has {} ({}), {} available now\n",
                     bytes_text(m.peak), bytes_text(m.host), m.ranks_on_host, m.ranks,
                     100 * m.uncertainty, bytes_text(s.host.limit), s.host.limit_source,
                     bytes_text(s.host.available));
    if (m.host > s.host.available)
        o << fmt::format("warning: the estimate is more than the {} available now: the run may "
                         "swap or be killed\n",
                         bytes_text(s.host.available));
    return o.str();
}

} // namespace mw::sim
