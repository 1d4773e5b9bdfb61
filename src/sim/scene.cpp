#include "millwear/sim/scene.hpp"

#include "millwear/core/error.hpp"
#include "millwear/geometry/mesh_io.hpp"

#include <fmt/format.h>

#include "scene_detail.hpp"
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mw::sim {

// The case loader's default of contact.smooth_fold_deg is the geometry's.
static_assert(io::ContactSpec{}.smooth_fold_deg == geometry::default_smooth_fold_deg);

Vec3 to_vec(const io::Real3& a) {
    return Vec3(a[0], a[1], a[2]);
}

contact::LawConfig law_config(const io::CaseSpec& c) {
    contact::LawConfig cfg;
    cfg.model = c.contact.model;
    cfg.tensile = c.contact.tensile;
    if (c.contact.linear) {
        cfg.k_n = c.contact.linear->k_n;
        cfg.k_t = c.contact.linear->k_t;
        cfg.tangential_damping_ratio = c.contact.linear->tangential_damping_ratio;
    }
    for (const auto& m : c.materials) {
        // A material without a density is a wall material: walls are rigid (infinite mass), and
        // the laws never read a wall's density (m_eff = m_ball).
        cfg.materials.push_back({m.name, m.density.value_or(std::numeric_limits<Real>::max()),
                                 m.youngs_modulus.value_or(0.0), m.poisson_ratio});
    }
    const std::size_t n = cfg.materials.size();
    cfg.pairs.assign(n * n, contact::PairProps{0.0, 1.0});
    for (const auto& in : c.interactions) {
        const int a = c.material_index(in.pair[0]), b = c.material_index(in.pair[1]);
        if (a < 0 || b < 0) continue; // the loader has already refused unknown names
        const contact::PairProps p{in.friction, in.restitution};
        cfg.pairs[static_cast<std::size_t>(a) * n + static_cast<std::size_t>(b)] = p;
        cfg.pairs[static_cast<std::size_t>(b) * n + static_cast<std::size_t>(a)] = p;
    }
    return cfg;
}

Bookkeeping bookkeeping(const io::CaseSpec& c) {
    Bookkeeping b;
    b.spectra = c.output.spectra;
    b.spectra_bins = static_cast<int>(c.output.spectra_bins);
    b.spectra_e_min = c.output.spectra_e_min;
    b.spectra_e_max = c.output.spectra_e_max;
    b.ball_energies = c.output.ball_energies;
    return b;
}

/// The time step of a case: dt, or dt_fraction of the critical scale. A dt above half the scale
/// (docs/physics.md §2: dt <= 2 sqrt(m_min/k_n)/2; Hertz: half the shortest contact time of the
/// pairs that meet) is refused, naming scene.dt.
void choose_time_step(const io::CaseSpec& c, Scene& s, std::span<const contact::BallSize> balls,
                      std::span<const TypeId> wall_materials, Real v_ref) {
    s.dt_scale = contact::critical_time_scale(s.engine.law, balls, wall_materials, v_ref);
    Real r_min = std::numeric_limits<Real>::infinity();
    for (const auto& b : balls) r_min = std::min(r_min, b.radius);
    s.engine.skin = c.scene.skin * r_min; // Verlet skin [m] (docs/performance.md §3)
    const std::string file = c.source.string();
    if (c.scene.dt) {
        const Real dt = *c.scene.dt;
        if (!(dt > 0)) throw InputError(file, "scene.dt", fmt::format("must be > 0 s, got {}", dt));
        if (dt > 0.5 * s.dt_scale)
            throw InputError(file, "scene.dt",
                             fmt::format("dt = {:.4g} s is above the stability limit {:.4g} s "
                                         "(half of {} = {:.4g} s); use dt <= "
                                         "{:.4g} s or scene.dt_fraction in (0, 0.5]",
                                         dt, 0.5 * s.dt_scale,
                                         s.engine.law.model == ContactModel::linear
                                             ? "2 sqrt(m_min/k_n)"
                                             : "the Hertz contact time of the ball-ball and "
                                               "ball-wall pairs at the reference speed",
                                         s.dt_scale, 0.5 * s.dt_scale));
        s.engine.dt = dt;
    } else {
        const Real f = c.scene.dt_fraction;
        if (!(f > 0 && f <= 0.5))
            throw InputError(file, "scene.dt_fraction",
                             fmt::format("must be in (0, 0.5], got {}", f));
        s.engine.dt = f * s.dt_scale;
    }
}

void note_ball(std::vector<contact::BallSize>& balls, TypeId material, Real mass, Real radius) {
    for (auto& b : balls)
        if (b.material == material) {
            if (radius < b.radius) b = {material, mass, radius};
            return;
        }
    balls.push_back({material, mass, radius});
}

void engine_settings(const io::CaseSpec& c, Scene& s) {
    s.engine.law = law_config(c);
    for (const auto& m : c.materials) s.material_names.push_back(m.name);
    s.engine.gravity = to_vec(c.scene.gravity);
    s.engine.book = bookkeeping(c);
    s.engine.balance_by_time = c.scene.balance == io::SlabBalance::time; // docs/parallel.md §5
}

Scene build_generic_scene(const io::CaseSpec& c) {
    Scene s;
    engine_settings(c, s);
    const std::string file = c.source.string();
    if (c.particles.empty())
        throw InputError(file, "particles", "a generic scene needs at least one [[particles]]");

    Real r_min = std::numeric_limits<Real>::infinity(), z_lo = r_min, z_hi = -r_min;
    Real v_max = 0;
    s.m_min = std::numeric_limits<Real>::infinity();
    std::vector<contact::BallSize> smallest; // per ball material
    std::vector<TypeId> wall_materials;
    for (std::size_t k = 0; k < c.particles.size(); ++k) {
        const auto& p = c.particles[k];
        const int mat = c.material_index(p.material);
        const ParticleInit init{to_vec(p.position), to_vec(p.velocity), to_vec(p.angular_velocity),
                                p.radius, static_cast<TypeId>(mat)};
        s.particles.push_back(init);
        const Real rho = s.engine.law.materials[static_cast<std::size_t>(mat)].density;
        const Real m = ball_mass(rho, p.radius);
        s.m_min = std::min(s.m_min, m);
        note_ball(smallest, static_cast<TypeId>(mat), m, p.radius);
        r_min = std::min(r_min, p.radius);
        z_lo = std::min(z_lo, init.position.z() - p.radius);
        z_hi = std::max(z_hi, init.position.z() + p.radius);
        v_max = std::max(v_max, init.velocity.norm());
    }
    s.engine.z_min = z_lo;
    s.engine.z_max = std::max(z_hi, z_lo + 4 * r_min);

    geometry::StaticWalls walls;
    for (std::size_t k = 0; k < c.walls.size(); ++k) {
        const auto& w = c.walls[k];
        const auto mat = static_cast<TypeId>(c.material_index(w.material));
        wall_materials.push_back(mat);
        if (w.type == io::WallType::plane) {
            walls.add_plane(to_vec(w.point), to_vec(w.normal), mat, file,
                            fmt::format("walls.{}.normal", k));
        } else {
            const geometry::SurfaceMesh raw = geometry::read_mesh(w.file.string());
            std::vector<Real> v = raw.vertices();
            for (std::size_t q = 0; q < v.size(); ++q) v[q] = w.scale * v[q] + w.offset[q % 3];
            walls.add_mesh(geometry::SurfaceMesh(std::move(v), raw.triangles(),
                                                 c.contact.smooth_fold_deg * pi / 180),
                           mat);
        }
    }
    s.walls = Walls(std::move(walls));
    // Hertz: the contact time at the fastest initial speed (at least 1 m/s) sets the scale.
    choose_time_step(c, s, smallest, wall_materials, std::max(v_max, 1.0));
    if (c.scene.steps)
        s.steps = *c.scene.steps;
    else if (c.scene.duration)
        s.steps = static_cast<std::int64_t>(std::ceil(*c.scene.duration / s.engine.dt - 1e-9));
    s.n_particles = static_cast<std::int64_t>(s.particles.size());
    return s;
}

ScenePart scene_part(MPI_Comm comm) {
    ScenePart p;
    MPI_Comm_rank(comm, &p.rank);
    MPI_Comm_size(comm, &p.size);
    return p;
}

Engine make_engine(MPI_Comm comm, Scene& s) {
    if (s.partial)
        return Engine(comm, s.engine, std::move(s.walls), std::move(s.particles),
                      std::move(s.particle_ids));
    return Engine(comm, s.engine, std::move(s.walls), std::move(s.particles));
}

Scene build_scene(const io::CaseSpec& c, ScenePart part) {
    if (part.size < 1 || part.rank < 0 || part.rank >= part.size)
        throw std::invalid_argument(
            fmt::format("build_scene: rank {} of {} ranks", part.rank, part.size));
    return c.is_mill() ? build_mill_scene(c, part) : build_generic_scene(c);
}

} // namespace mw::sim
