// Stress scenes that must run (issue 7, docs/robustness.md): the time step swept up to the
// validated limit, speeds up to 200 % of critical, a 50 % filling and a 10:1 size ratio, each a
// tiny Moys mill that keeps every ball inside, closes its energy balance and ends with no
// deep overlap.
#include "millwear/sim/engine.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>

#include "stress_support.hpp"
#include <string>

using namespace mw;
using namespace mw::stress;

namespace {

/// Runs the case, then checks what every stress scene must keep.
Finished run_and_check(const io::CaseSpec& c, const std::string& what,
                       std::int64_t expected_balls) {
    sim::RunOptions opt;
    opt.progress = false;
    opt.output = fresh_output(what);
    sim::run_case(MPI_COMM_WORLD, c, opt);
    const Finished d = read_result(opt.output);
    CHECK(d.n == expected_balls);
    CHECK(d.r.size() == static_cast<std::size_t>(expected_balls));
    CHECK(outside(d, 0.5 * c.mill->diameter, c.mill->length) == 0);
    // A tenth of a revolution from the fall, measured: -0.3 % to -4 % for dt_fraction 0.05 to
    // 0.35, +12 % at the validated limit 0.5 (more booked than lost, as the tangential reset's
    // stored energy does: docs/contact.md §7, the residual's item 3); an unstable step gains half
    // the scale.
    CHECK(std::abs(d.balance) < 0.2);
    CHECK(worst_pair_overlap(d) < 0.1);
    return d;
}

} // namespace

TEST_CASE("the time step swept up to the validated limit runs and keeps its balls",
          "[stress][dt]") {
    for (const char* f : {"0.05", "0.2", "0.35", "0.5"}) {
        DYNAMIC_SECTION("dt_fraction " << f) {
            const io::CaseSpec c = moys({std::string("scene.dt_fraction=") + f});
            const Finished d = run_and_check(c, std::string("dt_") + (f + 2), 300);
            INFO("energy balance error " << d.balance);
            // dt = f 2 sqrt(m/k) for the 6.7 mm steel balls, k_n = 4e5 N/m
            const double m = ball_mass(7800.0, 0.00335);
            CHECK(d.dt == Approx(std::stod(f) * 2 * std::sqrt(m / 4e5)).epsilon(1e-9));
        }
    }
}

TEST_CASE("speeds up to 200 % of critical", "[stress][speed]") {
    for (const char* s : {"1.0", "1.5", "2.0"}) {
        DYNAMIC_SECTION("fraction of critical " << s) {
            const io::CaseSpec c = moys(
                {std::string("mill.speed.fraction_critical=") + s, "run.record_revolutions=0.15"});
            run_and_check(c, std::string("speed_") + s, 300);
        }
    }
}

TEST_CASE("a 50 % filling", "[stress][filling]") {
    // 20 mm balls so that half the mill holds a few hundred of them
    const io::CaseSpec c =
        moys({"charge.filling=0.5", "charge.sizes.0.diameter=0.02", "run.record_revolutions=0.1"});
    const sim::Scene s = sim::build_scene(c);
    const auto n = static_cast<std::int64_t>(s.particles.size());
    INFO(n << " balls");
    CHECK(n > 300);
    run_and_check(c, "filling_50", n);
}

TEST_CASE("a 10:1 size ratio: cells from the largest ball, dt from the smallest",
          "[stress][sizes]") {
    const io::CaseSpec c = moys({"charge.fraction_by=number", "charge.sizes.0.diameter=0.02",
                                 "charge.sizes.0.fraction=0.5", "charge.sizes.1.diameter=0.002",
                                 "charge.sizes.1.fraction=0.5", "run.settle_revolutions=0.03",
                                 "run.record_revolutions=0.01"});
    sim::Scene s = sim::build_scene(c);
    const double m_small = ball_mass(7800.0, 0.001);
    CHECK(s.m_min == Approx(m_small).epsilon(1e-9));
    CHECK(s.engine.dt == Approx(0.1 * 2 * std::sqrt(m_small / 4e5)).epsilon(1e-9));
    {
        sim::Engine eng(MPI_COMM_WORLD, s.engine, std::move(s.walls), s.particles);
        CHECK(eng.cutoff() >= 0.02); // 2 r_max + skin: a big and a small ball always meet
    }
    const Finished d = run_and_check(c, "sizes_10to1", 300);
    int small = 0;
    for (double r : d.r) small += r < 0.005 ? 1 : 0;
    CHECK(small == 150);
}
