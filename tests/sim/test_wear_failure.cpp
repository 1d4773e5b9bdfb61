// A wear step whose update fails loses nothing (issue 27): the run stops with the checkpoint at
// the start of the step (the first step's too), the result so far with every completed step and
// the failed step's energies, and OUT.failed.h5 with the attempted update; --resume from that
// checkpoint with a changed [wear] setting continues, to the end the uninterrupted run reaches.
// A run stopped after a window's last step, before its update, makes that update on resume.
// The profile update is a stand-in (FakeUpdate) whose outcome the test chooses.
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "mpi_world.hpp"
#include "resume.hpp"
#include <filesystem>
#include <string>
#include <vector>

using namespace mw;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

/// 300 balls of the Moys mill, 3 wear steps of 0.01 + 0.02 revolution.
io::CaseSpec tiny_wear_case(const std::vector<std::string>& extra = {}) {
    std::vector<io::Override> o{
        io::parse_override("charge.count=300"),
        io::parse_override("run.settle_revolutions=0.01"),
        io::parse_override("run.record_revolutions=0.02"),
        io::parse_override("wear.steps=3"),
        io::parse_override("wear.rate=1e-9"),
    };
    for (const auto& e : extra) o.push_back(io::parse_override(e));
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

/// Steps of one wear step's DEM window.
std::int64_t steps_per_window(const io::CaseSpec& c) {
    const sim::Scene s = sim::build_scene(c);
    return s.settle_steps + s.record_steps;
}

fs::path name(const std::string& what) {
    return fs::current_path() / (what + "_np" + std::to_string(test::world_size()) + ".h5");
}

/// The update the test gives the run, in place of the TAO solver: every node 0.1 mm lower (a
/// valid worn lifter). With wear.objective.lambda = 0 it stands for an update gone wrong: once
/// the lifter has worn (the second step on), one node goes 10 m up, far beyond the shell, so the
/// worn mesh is invalid. `converges` is what it reports of its convergence.
struct FakeUpdate {
    bool converges = true;
    sim::WearOutcome operator()(const sim::WearProblem& p) const {
        const liner::LifterGrid& g = *p.grid;
        sim::WearOutcome o;
        o.heights = g.h;
        for (Real& h : o.heights) h -= 1e-4;
        if (p.objective->lambda == 0 && g.h != g.h0) o.heights[g.index(g.n() / 2, 0)] = 10.0;
        o.removed.assign(p.volume.size(), 0.0);
        o.iterations = 7;
        o.converged = converges;
        o.converged_reason = converges ? "CONVERGED_FAKE" : "DIVERGED_FAKE";
        return o;
    }
};

sim::RunOptions options(const fs::path& out, FakeUpdate u = {}) {
    sim::RunOptions o;
    o.progress = false;
    o.output = out;
    o.solver = u;
    return o;
}

/// The run's message, or "" when it finished.
std::string failure_of(const io::CaseSpec& c, const sim::RunOptions& o) {
    try {
        sim::run_case(MPI_COMM_WORLD, c, o);
    } catch (const RunFailure& e) {
        return e.what();
    }
    return {};
}

void remove_outputs(const fs::path& out) {
    MPI_Barrier(MPI_COMM_WORLD);
    if (test::world_rank() == 0)
        for (const fs::path& p : {out, sim::checkpoint_path(out), sim::failure_dump_path(out)})
            fs::remove(p);
    MPI_Barrier(MPI_COMM_WORLD);
}

std::vector<double> read(const output::H5File& f, const std::string& path) {
    INFO(path);
    REQUIRE(f.exists(path));
    return f.read_double(path);
}

/// The uninterrupted run with the valid update: the end a resumed run must reach.
const fs::path& reference() {
    static const fs::path out = [] {
        const fs::path p = name("wear_fail_reference");
        remove_outputs(p);
        sim::run_case(MPI_COMM_WORLD, tiny_wear_case(), options(p));
        return p;
    }();
    return out;
}

} // namespace

TEST_CASE("an invalid worn mesh stops the run at its wear step and loses nothing; --resume with "
          "another [wear] setting continues to the uninterrupted end",
          "[wear][failure][checkpoint]") {
    const io::CaseSpec bad = tiny_wear_case({"wear.objective.lambda=0"});
    const std::int64_t per = steps_per_window(bad);
    const fs::path out = name("wear_fail_mesh");
    remove_outputs(out);
    const std::string msg = failure_of(bad, options(out));
    INFO(msg);
    CHECK_THAT(msg, Contains("wear step 2 of 3 failed at its profile update: worn lifter mesh is "
                             "invalid"));
    CHECK_THAT(msg, Contains(out.string()));
    CHECK_THAT(msg, Contains(sim::failure_dump_path(out).string()));
    CHECK_THAT(msg, Contains("--resume " + sim::checkpoint_path(out).string()));
    CHECK_THAT(msg, Contains("the start of wear step 2"));

    const auto ref = output::H5File::open_read(MPI_COMM_WORLD, reference());
    { // the result so far: step 1 whole, the window of step 2 with the reason
        REQUIRE(fs::exists(out));
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, out);
        CHECK(f.attr_int64("/wear", "steps") == 1);
        CHECK(f.attr_int64("/wear", "failed_step") == 2);
        CHECK(f.attr_int64("/summary", "n_steps") == 2 * per);
        for (const char* d : {"height", "impact_energy", "predicted_volume", "removed_volume"})
            CHECK(read(f, std::string("/wear/step_000/") + d) ==
                  read(ref, std::string("/wear/step_000/") + d));
        // the failed step's window is the uninterrupted run's second window, bit for bit
        for (const char* d : {"height", "impact_energy", "abrasion_energy", "predicted_volume"})
            CHECK(read(f, std::string("/wear/step_001/") + d) ==
                  read(ref, std::string("/wear/step_001/") + d));
        CHECK_FALSE(f.exists("/wear/step_001/removed_volume"));
        CHECK_THAT(f.attr_string("/wear/step_001", "failed"), Contains("mesh is invalid"));
        CHECK_FALSE(f.exists("/wear/step_002"));
    }
    { // the attempted update and the solver's record
        REQUIRE(fs::exists(sim::failure_dump_path(out)));
        const auto d = output::H5File::open_read(MPI_COMM_WORLD, sim::failure_dump_path(out));
        CHECK(d.attr_int64("/failure", "wear_step") == 2);
        CHECK(d.attr_int64("/failure", "step") == 2 * per);
        CHECK_THAT(d.attr_string("/failure", "reason"), Contains("mesh is invalid"));
        const auto before = read(d, "/update/height_before");
        const auto tried = read(d, "/update/height_attempted");
        REQUIRE(tried.size() == before.size());
        std::size_t spikes = 0;
        for (double h : tried) spikes += h == 10.0 ? 1 : 0;
        CHECK(spikes == 1);
        CHECK(d.attr_int64("/update", "converged") == 1);
        CHECK(d.attr_string("/update", "converged_reason") == "CONVERGED_FAKE");
        CHECK(d.attr_int64("/update", "iterations") == 7);
        CHECK(read(d, "/update/impact_energy") == read(ref, "/wear/step_001/impact_energy"));
    }
    const fs::path ckpt = sim::checkpoint_path(out);
    { // the checkpoint at the start of the failed step
        REQUIRE(fs::exists(ckpt));
        const auto k = output::H5File::open_read(MPI_COMM_WORLD, ckpt);
        CHECK(k.attr_int64("/meta", "loop_step") == per);
        CHECK(k.attr_int64("/meta", "wear_step") == 1);
    }

    // resumed with another smoothing weight (the stand-in update is then valid): the run ends
    // where the uninterrupted one ends, bit for bit
    sim::RunOptions again = options(out);
    again.resume = ckpt;
    sim::run_case(MPI_COMM_WORLD, tiny_wear_case({"wear.objective.lambda=10"}), again);
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, out);
    CHECK(f.attr_int64("/wear", "steps") == 3);
    CHECK_FALSE(f.has_attr("/wear", "failed_step"));
    for (const char* d : {"/wear/step_003/height", "/wear/step_002/impact_energy",
                          "/cells/impact_energy", "/particles/final/position"})
        CHECK(read(f, d) == read(ref, d));
}

TEST_CASE("a profile update that did not converge stops the first wear step, which has its "
          "checkpoint; wear.require_convergence = false takes it",
          "[wear][failure][checkpoint]") {
    const io::CaseSpec c = tiny_wear_case();
    const fs::path out = name("wear_fail_converge");
    remove_outputs(out);
    const std::string msg = failure_of(c, options(out, FakeUpdate{false}));
    INFO(msg);
    CHECK_THAT(msg, Contains("wear step 1 of 3 failed at its profile update: the profile update "
                             "did not converge (DIVERGED_FAKE after 7 iterations)"));
    CHECK_THAT(msg, Contains("wear.require_convergence = false"));
    CHECK_THAT(msg, Contains("the start of wear step 1"));
    {
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, out);
        CHECK(f.attr_int64("/wear", "steps") == 0);
        CHECK(f.attr_int64("/wear", "failed_step") == 1);
        double e = 0;
        for (double x : read(f, "/wear/step_000/impact_energy")) e += x;
        CHECK(e > 0);
        const auto d = output::H5File::open_read(MPI_COMM_WORLD, sim::failure_dump_path(out));
        CHECK(d.attr_int64("/update", "converged") == 0);
        CHECK(d.attr_string("/update", "converged_reason") == "DIVERGED_FAKE");
        const auto k = output::H5File::open_read(MPI_COMM_WORLD, sim::checkpoint_path(out));
        CHECK(k.attr_int64("/meta", "loop_step") == 0);
    }

    const fs::path taken = name("wear_fail_converge_taken");
    remove_outputs(taken);
    CHECK(failure_of(tiny_wear_case({"wear.require_convergence=false"}),
                     options(taken, FakeUpdate{false}))
              .empty());
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, taken);
    CHECK(f.attr_int64("/wear", "steps") == 3);
    const auto ref = output::H5File::open_read(MPI_COMM_WORLD, reference());
    CHECK(read(f, "/wear/step_003/height") == read(ref, "/wear/step_003/height"));
}

TEST_CASE("a run stopped after a window's last step makes that window's wear update on resume",
          "[wear][checkpoint]") {
    const io::CaseSpec c = tiny_wear_case();
    const fs::path out = name("wear_stop_at_window_end");
    remove_outputs(out);
    sim::RunOptions o = options(out);
    o.stop_after = steps_per_window(c); // the checkpoint comes before the first update
    sim::run_case(MPI_COMM_WORLD, c, o);
    {
        const auto k = output::H5File::open_read(MPI_COMM_WORLD, sim::checkpoint_path(out));
        CHECK(k.attr_int64("/meta", "wear_step") == 0);
    }
    mw::test::resume_to_end(c, o);
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, out);
    const auto ref = output::H5File::open_read(MPI_COMM_WORLD, reference());
    CHECK(f.attr_int64("/wear", "steps") == 3);
    for (const char* d : {"/wear/step_000/impact_energy", "/wear/step_003/height",
                          "/cells/impact_energy", "/particles/final/position"})
        CHECK(read(f, d) == read(ref, d));
}
