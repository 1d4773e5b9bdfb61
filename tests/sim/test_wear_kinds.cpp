// Mixed lifters with a wear cycle (issue 26, docs/geometry.md §4c): each lifter kind wears on the
// mean energies of its own lifters, one profile update per kind, every kind advancing the same
// hours; /wear/step_NNN holds kind 0, /wear/step_NNN/kind_K the others; a resumed run is the
// uninterrupted one bit for bit.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "profile_solver.hpp"
#include "resume.hpp"
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

using namespace mw;
namespace fs = std::filesystem;

namespace {

constexpr int n_lifters = 12;

std::string tag() {
    int size = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    return "_np" + std::to_string(size);
}

/// The small Moys mill (cases/moys2001/mill60.toml, 400 balls, short windows) with two lifter
/// kinds, both the case's 22 mm square lifter, in the pattern [0, 1], worn in 2 adaptive steps
/// of at most 1 mm by a law.
io::CaseSpec two_kind_case() {
    const fs::path src = fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml";
    std::ifstream in(src);
    std::stringstream text;
    text << in.rdbuf();
    int rank = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    const fs::path cs = fs::current_path() / ("wear_kinds" + tag() + ".toml");
    if (rank == 0) {
        std::ofstream out(cs);
        out << text.str()
            << "\n[[lifters.kinds]]\n[[lifters.kinds]]\n"
               "[wear]\nsteps = 2\nmax_depth_per_step = 0.001\n[wear.law]\nmaterial = \"m\"\n"
               "W = 1e-13\nW_unit = \"m^3/J\"\na_impact = 1.0\na_abrasion = 0.5\n";
    }
    MPI_Barrier(MPI_COMM_WORLD);
    std::vector<io::Override> o;
    for (const std::string set : {"lifters.pattern=[0, 1]", "charge.count=400",
                                  "run.settle_revolutions=0.03", "run.record_revolutions=0.06"})
        o.push_back(io::parse_override(set));
    return io::load_case(cs, o);
}

sim::RunOptions options(const std::string& what) {
    sim::RunOptions o;
    o.progress = false;
    o.solver = apps::solve_profile;
    o.output = fs::current_path() / (what + tag() + ".h5");
    return o;
}

/// /wear/step_NNN of kind 0, /wear/step_NNN/kind_K of the others.
std::string step_group(int step, int kind) {
    return kind == 0 ? fmt::format("/wear/step_{:03}", step)
                     : fmt::format("/wear/step_{:03}/kind_{}", step, kind);
}

double sum(const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s;
}

} // namespace

TEST_CASE("mixed lifters: each kind wears its own predicted volume from its own lifters' "
          "energies, every kind the same hours, and a resumed run is the uninterrupted one",
          "[wear][kinds][checkpoint]") {
    const io::CaseSpec c = two_kind_case();
    REQUIRE(c.lifters->n_kinds() == 2);
    const sim::RunOptions opt = options("wear_kinds_whole");
    sim::run_case(MPI_COMM_WORLD, c, opt);

    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    REQUIRE(f.attr_int64("/wear", "steps") == 2);
    REQUIRE(f.attr_int64("/wear", "kinds") == 2);
    const std::int64_t life_kind = f.attr_int64("/wear", "life_kind");
    CHECK((life_kind == 0 || life_kind == 1));
    CHECK(f.attr_string("/wear", "life_line").find("lifter kind") != std::string::npos);
    // both kinds are the case's new lifter: age 0 at the start, then the steps' hours
    CHECK(f.read_double("/wear/kind_start_service_hours") == std::vector<double>{0.0, 0.0});
    CHECK(f.attr_double(step_group(1, 1), "service_hours") ==
          f.attr_double(step_group(0, 1), "hours") + f.attr_double(step_group(1, 1), "hours"));

    for (int step = 0; step < 2; ++step) {
        const double h0 = f.attr_double(step_group(step, 0), "hours");
        const double h1 = f.attr_double(step_group(step, 1), "hours");
        INFO("step " << step << ": hours " << h0 << ", " << h1);
        CHECK(std::isfinite(h0));
        CHECK(h0 > 0);
        CHECK(h0 == h1); // every kind advances the same hours
        for (int kind = 0; kind < 2; ++kind) {
            const std::string g = step_group(step, kind);
            const double V = sum(f.read_double(g + "/predicted_volume"));
            const double Vr = sum(f.read_double(g + "/removed_volume"));
            INFO("kind " << kind << ": sum V = " << V << ", sum V' = " << Vr);
            CHECK(V > 0);
            CHECK(std::abs(Vr - V) <= 0.01 * V);
        }
    }

    // the last window's energies are in /cells, per lifter: kind K's cells are the mean over
    // the lifters k with pattern[k mod 2] = K
    const std::vector<double> by_lifter = f.read_double("/cells/impact_energy_by_lifter");
    const std::vector<double> ab_lifter = f.read_double("/cells/abrasion_energy_by_lifter");
    REQUIRE(by_lifter.size() % n_lifters == 0);
    const std::size_t nm = by_lifter.size() / n_lifters;
    std::vector<std::vector<double>> kind_impact(2);
    for (int kind = 0; kind < 2; ++kind) {
        std::vector<double> mean(nm, 0.0), mean_ab(nm, 0.0);
        for (int k = kind; k < n_lifters; k += 2)
            for (std::size_t q = 0; q < nm; ++q) {
                mean[q] += by_lifter[static_cast<std::size_t>(k) * nm + q] / (n_lifters / 2);
                mean_ab[q] += ab_lifter[static_cast<std::size_t>(k) * nm + q] / (n_lifters / 2);
            }
        const std::vector<double> e = f.read_double(step_group(1, kind) + "/impact_energy");
        const std::vector<double> a = f.read_double(step_group(1, kind) + "/abrasion_energy");
        REQUIRE(e.size() == nm);
        REQUIRE(a.size() == nm);
        const double scale = sum(mean), scale_ab = sum(mean_ab);
        REQUIRE(scale > 0);
        for (std::size_t q = 0; q < nm; ++q) {
            INFO("kind " << kind << " cell " << q);
            CHECK(std::abs(e[q] - mean[q]) <= 1e-12 * scale);
            CHECK(std::abs(a[q] - mean_ab[q]) <= 1e-12 * scale_ab);
        }
        kind_impact[static_cast<std::size_t>(kind)] = e;
    }
    // the two kinds' lifters met different balls: their energies, and so their wear, differ
    CHECK(kind_impact[0] != kind_impact[1]);
    CHECK(f.read_double(step_group(2, 0) + "/height") !=
          f.read_double(step_group(2, 1) + "/height"));

    // stopped inside the second window, resumed: every kind's heights bit for bit
    sim::RunOptions a = options("wear_kinds_parts");
    const std::int64_t per = f.attr_int64("/summary", "n_steps") / 2;
    a.stop_after = per + per / 2;
    sim::run_case(MPI_COMM_WORLD, c, a);
    mw::test::resume_to_end(c, a);
    const auto g = output::H5File::open_read(MPI_COMM_WORLD, a.output);
    REQUIRE(g.attr_int64("/wear", "steps") == 2);
    for (int step = 0; step <= 2; ++step)
        for (int kind = 0; kind < 2; ++kind) {
            INFO("step " << step << " kind " << kind);
            CHECK(g.read_double(step_group(step, kind) + "/height") ==
                  f.read_double(step_group(step, kind) + "/height"));
            if (step < 2) {
                CHECK(g.read_double(step_group(step, kind) + "/removed_volume") ==
                      f.read_double(step_group(step, kind) + "/removed_volume"));
                CHECK(g.attr_double(step_group(step, kind), "hours") ==
                      f.attr_double(step_group(step, kind), "hours"));
            }
        }
    CHECK(g.attr_string("/wear", "life_line") == f.attr_string("/wear", "life_line"));
}

// A failed update of a kind other than 0 (here kind 1's worn mesh is invalid) stops the step
// with nothing worn: /wear/step_000 keeps kind 0's window, `failed_kind` names kind 1, the kinds
// already set go back to the step's start, and OUT.failed.h5 holds kind 1's attempted update.
TEST_CASE("mixed lifters: a failed update of kind 1 is kind 1's, and wears no kind",
          "[wear][kinds][failure]") {
    std::vector<io::Override> extra{io::parse_override(
        "lifters.kinds=[{}, {operators = [{type = \"raise\", height = 0.001}]}]")};
    io::CaseSpec c = two_kind_case();
    const fs::path cs = c.source;
    std::vector<io::Override> o;
    for (const std::string set : {"lifters.pattern=[0, 1]", "charge.count=400",
                                  "run.settle_revolutions=0.03", "run.record_revolutions=0.06"})
        o.push_back(io::parse_override(set));
    o.push_back(extra[0]);
    c = io::load_case(cs, o);
    REQUIRE(c.lifters->n_kinds() == 2);
    sim::RunOptions opt = options("wear_kinds_fail");
    // every node 0.1 mm lower, except on the raised kind 1 (23 mm high): one node 10 m up
    opt.solver = [](const sim::WearProblem& p) {
        const liner::LifterGrid& g = *p.grid;
        sim::WearOutcome out;
        out.heights = g.h;
        for (Real& h : out.heights) h -= 1e-4;
        if (*std::max_element(g.h.begin(), g.h.end()) > 0.0225)
            out.heights[g.index(g.n() / 2, 0)] = 10.0;
        out.removed.assign(p.volume.size(), 0.0);
        out.converged = true;
        out.converged_reason = "CONVERGED_FAKE";
        return out;
    };
    std::string msg;
    try {
        sim::run_case(MPI_COMM_WORLD, c, opt);
    } catch (const RunFailure& e) {
        msg = e.what();
    }
    INFO(msg);
    REQUIRE(msg.find("lifter kind 1") != std::string::npos);
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    CHECK(f.attr_int64("/wear", "failed_step") == 1);
    CHECK(f.attr_int64("/wear", "failed_kind") == 1);
    CHECK_FALSE(f.exists("/wear/step_000/removed_volume"));
    const std::vector<double> h0 = f.read_double("/wear/step_000/height");
    CHECK(*std::max_element(h0.begin(), h0.end()) == Approx(0.022).margin(1e-12)); // kind 0's
    CHECK(f.read_double("/cells/height") == h0); // kind 0 back at the step's start: not worn
    const auto d = output::H5File::open_read(MPI_COMM_WORLD, sim::failure_dump_path(opt.output));
    CHECK(d.attr_int64("/failure", "lifter_kind") == 1);
    const std::vector<double> before = d.read_double("/update/height_before");
    CHECK(*std::max_element(before.begin(), before.end()) == Approx(0.023).margin(1e-12));
    const std::vector<double> tried = d.read_double("/update/height_attempted");
    CHECK(*std::max_element(tried.begin(), tried.end()) == 10.0);
}
