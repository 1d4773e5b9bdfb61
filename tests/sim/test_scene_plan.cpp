// The plan of a case (sim::plan_scene, check_scale): the counts, time step and steps build_scene
// gives, from the case alone; the memory model; the refusal of a case that cannot fit, before
// anything grows with the balls; the lifters' summary and the units warning.
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

using namespace mw;
namespace fs = std::filesystem;

namespace {

const fs::path cases_dir = fs::path(MW_SOURCE_DIR) / "cases";
const fs::path io_data = fs::path(MW_SOURCE_DIR) / "tests" / "io" / "data";

io::CaseSpec load(const fs::path& f, const std::vector<std::string>& sets = {}) {
    std::vector<io::Override> o;
    for (const auto& s : sets) o.push_back(io::parse_override(s));
    return io::load_case(f, o);
}

} // namespace

TEST_CASE("the plan counts what build_scene builds, for every case in cases/", "[sim][plan]") {
    for (const char* name : {"moys2001/mill50.toml", "moys2001/mill60.toml",
                             "valderrama1996/deflector.toml", "valderrama1996/no_deflector.toml",
                             "lethabo/slice.toml", "lethabo/full3d.toml", "matimba/slice.toml"}) {
        INFO(name);
        const io::CaseSpec c = load(cases_dir / name);
        const sim::ScenePlan p = sim::plan_scene(c);
        const sim::Scene s = sim::build_scene(c);
        CHECK(p.n_balls == s.n_particles);
        CHECK(p.balls_per_class == s.balls_per_class);
        CHECK(p.dt == s.engine.dt);
        CHECK(p.dt_scale == s.dt_scale);
        CHECK(p.m_min == s.m_min);
        CHECK(p.charge_mass == Approx(s.charge_mass).epsilon(1e-9));
        CHECK(p.rpm == s.rpm);
        CHECK(p.steps_per_revolution == s.steps_per_revolution);
        CHECK(p.settle_steps == s.settle_steps);
        CHECK(p.record_steps == s.record_steps);
        CHECK(p.steps == (s.settle_steps + s.record_steps) * (c.wear ? c.wear->steps : 1));
        REQUIRE(p.lifters);
        CHECK(p.lifters->count == c.lifters->count);
        CHECK(p.warnings.empty());
    }
}

TEST_CASE("the plan's lifters, charge by mass and a profile 1000 times too small", "[sim][plan]") {
    const io::CaseSpec moys = load(cases_dir / "moys2001/mill60.toml");
    const sim::ScenePlan p = sim::plan_scene(moys);
    REQUIRE(p.lifters);
    CHECK(p.lifters->height == Approx(0.022));
    CHECK(p.lifters->base_width == Approx(0.022));
    CHECK(p.lifters->front_angle_deg == 90);
    CHECK(p.lifters->cells_around == 22);
    CHECK(p.lifters->cell_min == Approx(0.001));
    CHECK(p.lifters->cell_max == Approx(0.001));
    CHECK(p.lifters->spacing == "uniform");
    CHECK(p.critical_diameter == Approx(0.55 - 0.0067));
    CHECK(p.filling == Approx(0.2).epsilon(1e-3));
    // half the mass in balls of half the diameter: 8 times as many
    const sim::ScenePlan m =
        sim::plan_scene(load(cases_dir / "moys2001/mill60.toml",
                             {"charge.count=9000", "charge.sizes.0.fraction=0.5",
                              "charge.sizes.1.diameter=0.00335", "charge.sizes.1.fraction=0.5"}));
    REQUIRE(m.balls_per_class.size() == 2);
    CHECK(m.balls_per_class[0] == 1000);
    CHECK(m.balls_per_class[1] == 8000);
    CHECK(m.class_mass[0] == Approx(m.class_mass[1]));
    // a Valderrama trapezoid from its file: the face angles the profile gives
    const sim::ScenePlan v = sim::plan_scene(load(cases_dir / "valderrama1996/no_deflector.toml"));
    REQUIRE(v.lifters);
    CHECK(v.lifters->front_angle_deg < 90);
    CHECK(v.lifters->spacing == "cosine-graded");
    // the square lifter with metres under mm columns: built, and warned about
    const sim::ScenePlan w =
        sim::plan_scene(load(io_data / "moys_60.toml", {"lifters.profile=square22_m_as_mm.csv"}));
    REQUIRE(w.warnings.size() == 1);
    CHECK_THAT(w.warnings[0],
               Catch::Contains("lifters.profile") && Catch::Contains("are the units right"));
    CHECK(sim::plan_scene(load(io_data / "moys_60.toml")).warnings.empty());
}

TEST_CASE("memory model: every rank places the whole charge, then holds its slab", "[sim][plan]") {
    const sim::ScenePlan p = sim::plan_scene(load(cases_dir / "lethabo/full3d.toml"));
    const sim::MemoryPlan one = sim::plan_memory(p, 1, 1);
    const sim::MemoryPlan four = sim::plan_memory(p, 4, 4);
    CHECK(one.peak == Approx(one.fixed + one.engine));
    CHECK(one.host == one.peak);
    CHECK(four.engine < 0.4 * one.engine); // a quarter of the balls and their ghosts
    CHECK(four.engine > 0.25 * one.engine);
    CHECK(four.setup > 0.5 * one.setup); // the whole charge placed on each rank
    CHECK(four.host == Approx(4 * four.peak));
    CHECK(sim::plan_memory(p, 4, 2).host == Approx(2 * four.peak)); // two hosts of two ranks
    CHECK(one.fixed >
          sim::plan_memory(sim::plan_scene(load(cases_dir / "moys2001/mill60.toml")), 1, 1)
              .fixed); // the wear case loads the PETSc/TAO plug-in
}

TEST_CASE("a case that cannot fit is refused before anything grows with the balls",
          "[sim][plan][mpi]") {
    // 0.2 mm balls in the Moys mill made 10 times longer: 1.6e9 balls (the placement reserved
    // 63 GB for them and died in std::bad_alloc)
    const io::CaseSpec c = load(cases_dir / "moys2001/mill50.toml",
                                {"charge.sizes.0.diameter=0.0002", "mill.length=0.23"});
    const auto t0 = std::chrono::steady_clock::now();
    const sim::ScenePlan p = sim::plan_scene(c);
    CHECK(p.n_balls > 1'500'000'000);
    try {
        (void)sim::check_scale(MPI_COMM_WORLD, c);
        FAIL("no InputError");
    } catch (const InputError& e) {
        CHECK(e.key() == "charge.filling");
        CHECK_THAT(e.why(), Catch::Contains("balls") &&
                                Catch::Contains("charge.sizes.0.diameter") &&
                                Catch::Contains("more than the") && Catch::Contains("allows"));
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(s < 5.0); // counted, not built: placing 1.6e9 balls takes hours
    // more balls than the generator's 2^31 - 1: refused by the plan itself
    CHECK_THROWS_WITH(sim::plan_scene(load(cases_dir / "moys2001/mill50.toml",
                                           {"charge.sizes.0.diameter=0.0001", "mill.length=0.23"})),
                      Catch::Contains("charge.filling") && Catch::Contains("2^31 - 1"));
    // the case as written fits
    CHECK_NOTHROW(sim::check_scale(MPI_COMM_WORLD, load(cases_dir / "moys2001/mill50.toml")));
}
