// End to end: a generic scene from its TOML file through sim::run_case to the HDF5 result, on
// all ranks and on one; the two files hold the same particles in id order.
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/slab_decomposition.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

using namespace mw;
namespace fs = std::filesystem;

namespace {
const fs::path data = fs::path(MW_SOURCE_DIR) / "tests/sim/data";
}

TEST_CASE("a generic scene runs end to end and writes its results in id order", "[run][io]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const io::CaseSpec c = io::load_case(data / "drop.toml");
    const fs::path all = fs::current_path() / ("run_world_np" + std::to_string(size) + ".h5");
    sim::RunOptions opt;
    opt.output = all;
    opt.progress = false;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    REQUIRE(fs::exists(all));
    REQUIRE_FALSE(fs::exists(all.string() + ".tmp"));

    // the same case on one rank
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);
    if (rank == 0) {
        const fs::path one = fs::current_path() / ("run_self_np" + std::to_string(size) + ".h5");
        opt.output = one;
        sim::run_case(self, c, opt);
        auto a = output::H5File::open_read(self, all);
        auto b = output::H5File::open_read(self, one);
        const auto xa = a.read_double("/particles/final/position");
        const auto xb = b.read_double("/particles/final/position");
        REQUIRE(xa.size() == 12);
        REQUIRE(xb.size() == 12);
        for (std::size_t k = 0; k < xa.size(); ++k) CHECK(xa[k] == Approx(xb[k]).margin(1e-12));
        const auto ids = a.read_int64("/particles/final/id");
        for (std::size_t k = 0; k < ids.size(); ++k) CHECK(ids[k] == static_cast<std::int64_t>(k));
        CHECK(a.attr_int64("/summary", "n_particles") == 4);
        CHECK(a.attr_int64("/summary", "ranks") == size);
        CHECK(a.attr_double("/summary", "particle_steps_per_second") > 0);
        const auto steps = a.attr_int64("/summary", "n_steps");
        CHECK(a.dims("/particles/trajectory/position")[0] == static_cast<hsize_t>(steps / 100 + 1));
        CHECK(a.units("/particles/final/position") == "m");
        // the balls fell and came to rest on the plane or on each other: no ball below it
        for (std::size_t k = 0; k < 4; ++k) CHECK(xa[3 * k + 1] > 0.007);
        CHECK(std::abs(a.attr_double("/summary", "energy_balance_error")) < 0.02);
        MPI_Comm_free(&self);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

TEST_CASE("a short mill run writes the same energies and forces on 1 and N ranks",
          "[run][io][mpi][mill]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    // A short, non-chaotic window: 300 balls falling onto the shell and the lifters.
    // with the energy of every ball (output.ball_energies), and on rank 0 once more without it
    std::vector<io::Override> o{io::parse_override("charge.count=300"),
                                io::parse_override("run.settle_revolutions=0.002"),
                                io::parse_override("run.record_revolutions=0.004")};
    const fs::path mill = fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml";
    const io::CaseSpec no_balls = io::load_case(mill, o);
    o.push_back(io::parse_override("output.ball_energies=true"));
    const io::CaseSpec c = io::load_case(mill, o);
    sim::RunOptions opt;
    opt.progress = false;
    opt.output = fs::current_path() / ("mill_world_np" + std::to_string(size) + ".h5");
    sim::run_case(MPI_COMM_WORLD, c, opt);
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);
    if (rank == 0) {
        sim::RunOptions one = opt;
        one.output = fs::current_path() / ("mill_self_np" + std::to_string(size) + ".h5");
        sim::run_case(self, c, one);
        const auto a = output::H5File::open_read(self, opt.output);
        const auto b = output::H5File::open_read(self, one.output);
        for (const char* path :
             {"/facets/impact_energy", "/facets/abrasion_energy", "/cells/impact_energy",
              "/cells/abrasion_energy", "/lifters/force_normal", "/lifters/force_tangential",
              "/particles/final/position", "/particles/final/impact_energy",
              "/particles/final/abrasion_energy", "/balls/impact_energy_per_ball",
              "/balls/abrasion_energy_per_ball"}) {
            INFO(path);
            const auto x = a.read_double(path), y = b.read_double(path);
            REQUIRE(x.size() == y.size());
            double scale = 0;
            for (double v : y)
                if (std::isfinite(v)) scale = std::max(scale, std::abs(v));
            double worst = 0;
            for (std::size_t k = 0; k < x.size(); ++k)
                if (std::isfinite(x[k]) || std::isfinite(y[k]))
                    worst = std::max(worst, std::abs(x[k] - y[k]));
            INFO("largest difference " << worst << " of " << scale);
            CHECK(scale > 0);
            CHECK(worst <= 1e-9 * scale);
        }
        // the ball wear of the one size class is the mean of the balls' energies: the engine
        // books it per class (a ghost's half of a contact on the rank that computes it)
        for (const auto& [per_ball, per_class] :
             {std::pair{"/particles/final/impact_energy", "/balls/impact_energy_per_ball"},
              std::pair{"/particles/final/abrasion_energy", "/balls/abrasion_energy_per_ball"}}) {
            INFO(per_class);
            const auto e = a.read_double(per_ball);
            const auto m = a.read_double(per_class);
            REQUIRE(m.size() == 1);
            REQUIRE(e.size() == 300);
            double sum = 0;
            for (double v : e) sum += v;
            CHECK(m[0] > 0);
            CHECK(std::abs(m[0] - sum / 300) <= 1e-9 * m[0]);
        }
        // without the energy per ball: the same ball wear, and no per-ball datasets
        sim::RunOptions off = one;
        off.output = fs::current_path() / ("mill_self_off_np" + std::to_string(size) + ".h5");
        sim::run_case(self, no_balls, off);
        const auto z = output::H5File::open_read(self, off.output);
        CHECK_FALSE(z.exists("/particles/final/impact_energy"));
        CHECK_FALSE(z.exists("/particles/final/abrasion_energy"));
        CHECK(z.read_double("/particles/final/position") ==
              b.read_double("/particles/final/position"));
        for (const char* path :
             {"/balls/impact_energy_per_ball", "/balls/abrasion_energy_per_ball"})
            CHECK(z.read_double(path) == b.read_double(path));

        // the spectra count every collision event that ended in the window
        const auto e = a.attr_int64("/spectra/ball_wall", "events");
        CHECK(e > 0);
        CHECK(e == b.attr_int64("/spectra/ball_wall", "events"));
        MPI_Comm_free(&self);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

TEST_CASE("each rank builds only its part of a mill's charge, and the engine is the same",
          "[run][scene][mpi]") {
    // build_scene with a ScenePart keeps the balls of the rank's first slab with their global
    // ids (the whole list would be 88 B a ball on every rank, docs/performance.md §5); the engine
    // built from the parts holds the same store, bit for bit, as the one built from the whole
    // list, and steps to the same state
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const std::vector<io::Override> sets{io::parse_override("charge.count=600")};
    const io::CaseSpec c =
        io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", sets);
    sim::Scene whole = sim::build_scene(c);
    sim::Scene part = sim::build_scene(c, sim::scene_part(MPI_COMM_WORLD));
    REQUIRE(whole.particles.size() == 600);
    CHECK_FALSE(whole.partial);
    CHECK(whole.particle_ids.empty());
    CHECK(whole.n_particles == 600);
    CHECK(part.n_particles == 600);
    CHECK(part.partial == (size > 1));
    if (size > 1) {
        REQUIRE(part.particle_ids.size() == part.particles.size());
        const auto mine = static_cast<long long>(part.particles.size());
        long long total = 0;
        MPI_Allreduce(&mine, &total, 1, MPI_LONG_LONG, MPI_SUM, MPI_COMM_WORLD);
        CHECK(total == 600);
        CHECK(mine < 600); // a part, not the whole list
        const std::vector<Real> slabs =
            parallel::SlabDecomposition::equal_bounds(part.engine.z_min, part.engine.z_max, size);
        std::size_t wrong = 0;
        for (std::size_t k = 0; k < part.particles.size(); ++k) {
            const auto id = static_cast<std::size_t>(part.particle_ids[k]);
            const sim::ParticleInit& p = part.particles[k];
            const sim::ParticleInit& w = whole.particles.at(id);
            wrong += p.position == w.position && p.radius == w.radius && p.material == w.material &&
                             parallel::SlabDecomposition::owner_in(slabs, p.position.z()) == rank &&
                             (k == 0 || part.particle_ids[k] > part.particle_ids[k - 1])
                         ? 0
                         : 1;
        }
        CHECK(wrong == 0);
    } else {
        CHECK(part.particles.size() == 600);
    }
    // the scenes agree on everything else
    CHECK(part.engine.dt == whole.engine.dt);
    CHECK(part.charge_mass == whole.charge_mass);
    CHECK(part.m_min == whole.m_min);
    CHECK(part.balls_per_class == whole.balls_per_class);

    sim::Engine a(MPI_COMM_WORLD, whole.engine, std::move(whole.walls), std::move(whole.particles));
    sim::Engine b = sim::make_engine(MPI_COMM_WORLD, part);
    CHECK(part.particles.empty()); // freed into the engine
    CHECK(part.particle_ids.empty());
    CHECK(a.global_count() == 600);
    CHECK(b.global_count() == 600);
    CHECK(a.cutoff() == b.cutoff());
    const auto same_store = [&]() {
        const ParticleStore &x = a.particles(), &y = b.particles();
        return x.n_owned == y.n_owned && x.id == y.id &&
               std::equal(x.position.raw().begin(), x.position.raw().begin() + 3 * x.n_owned,
                          y.position.raw().begin()) &&
               std::equal(x.velocity.raw().begin(), x.velocity.raw().begin() + 3 * x.n_owned,
                          y.velocity.raw().begin());
    };
    CHECK(same_store());
    a.run(300);
    b.run(300);
    CHECK(same_store());
}

TEST_CASE("Hertz: a near-rigid wall sets the time step through its E* with the ball",
          "[run][scene][hertz]") {
    // A 0.1 m aluminium sphere at 0.2 m/s against a plane of E = 1e20 Pa (the usual way to write
    // a rigid wall), scene.dt = 1e-6 s. The limit comes from the ball-wall pair (m* = m, R* = r,
    // E* of aluminium against the wall) at the scene's reference speed 1 m/s, not from the
    // wall-wall pair, whose E* = 5.5e19 Pa gave a limit of 3.3e-8 s and refused the case.
    const io::CaseSpec c = io::load_case(data / "hertz_rigid_wall.toml");
    sim::Scene s = sim::build_scene(c);
    const Real r = 0.05, m = ball_mass(2700.0, r);
    const Real es = 1 / ((1 - 0.33 * 0.33) / 7.0e10 + (1 - 0.3 * 0.3) / 1.0e20);
    // Hertz contact duration t_c = 2.87 (m*^2 / (R* E*^2 v))^{1/5}
    const auto t_c = [&](Real v) { return 2.87 * std::pow(m * m / (r * es * es * v), 0.2); };
    CHECK(s.dt_scale == Approx(t_c(1.0)).epsilon(1e-3));
    CHECK(s.engine.dt == 1.0e-6);
    // the engine's contact at 0.2 m/s lasts t_c(0.2) (longer than the scale at 1 m/s) and gives
    // the speed back (e = 1)
    sim::Engine eng = sim::make_engine(MPI_COMM_WORLD, s);
    int steps_in_contact = 0;
    Real vy = 0;
    for (std::int64_t k = 0; k < s.steps; ++k) {
        eng.step();
        const ParticleStore& p = eng.particles();
        Real y[2] = {std::numeric_limits<Real>::infinity(), -std::numeric_limits<Real>::infinity()};
        if (p.n_owned > 0) {
            y[0] = p.position[0].y();
            y[1] = p.velocity[0].y();
        }
        Real out[2];
        MPI_Allreduce(&y[0], &out[0], 1, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
        MPI_Allreduce(&y[1], &out[1], 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
        steps_in_contact += out[0] < r ? 1 : 0;
        vy = out[1];
    }
    const Real duration = steps_in_contact * s.engine.dt;
    INFO("contact " << duration << " s, Hertz " << t_c(0.2) << " s, scale " << s.dt_scale << " s");
    CHECK(duration == Approx(t_c(0.2)).epsilon(5e-3));
    CHECK(duration > s.dt_scale);
    CHECK(vy == Approx(0.2).epsilon(1e-3));
}

TEST_CASE("contact.smooth_fold_deg reaches the lifters and the static meshes", "[run][scene]") {
    // The Valderrama mill with its deflector plate: the case's smooth fold is the lifter mesh's
    // and the plate's (default 30 deg; --set changes it), and a fold of 75 deg, the trapezoid's
    // front, joins the lifter's top and front into one smooth surface at 80 deg only.
    const fs::path file = fs::path(MW_SOURCE_DIR) / "cases/valderrama1996/deflector.toml";
    const std::vector<io::Override> tiny{io::parse_override("charge.count=10")};
    for (const Real fold : {30.0, 80.0}) {
        std::vector<io::Override> sets = tiny;
        if (fold != 30.0) sets.push_back(io::parse_override("contact.smooth_fold_deg=80"));
        const sim::Scene s = sim::build_scene(io::load_case(file, sets));
        const sim::MillWalls* m = s.walls.mill();
        REQUIRE(m != nullptr);
        const geometry::SurfaceMesh& lifter = m->liner.reference_lifter();
        CHECK(lifter.smooth_fold() == Approx(fold * pi / 180));
        REQUIRE(m->liner.static_walls().n_meshes() == 1);
        CHECK(m->liner.static_walls().mesh(0).smooth_fold() == Approx(fold * pi / 180));
        CHECK(lifter.n_surfaces() == (fold < 75 ? 3 : 1)); // front, top, back
    }
}
