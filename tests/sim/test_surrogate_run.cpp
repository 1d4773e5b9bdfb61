// The surrogate wear mode (wear.energies = "surrogate", docs/models.md §1): no DEM, the model's
// energies on the divisions, the same profile update, /wear/step_NNN in the DEM cycle's layout.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/wear/surrogate.hpp"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "case_text.hpp"
#include "mpi_world.hpp"
#include "profile_solver.hpp"
#include <cmath>
#include <filesystem>
#include <fstream>

using namespace mw;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

using test::world_rank;
using test::world_size;
void write_file(const fs::path& p, const std::string& text) {
    test::write_on_rank0(p, text);
}

/// A small mill with a lifter of the given profile (cm) and a surrogate wear section.
std::string case_text(const std::string& profile, const std::string& surrogate, Real length) {
    return test::kSteelOnLiner + fmt::format(R"(
[mill]
diameter = 1.0
length = {}
material = "liner"
[mill.speed]
fraction_critical = 0.75
[lifters]
count = 8
profile = "{}"
[charge]
filling = 0.2
material = "steel"
[[charge.sizes]]
diameter = 0.02
fraction = 1.0
[run]
record_revolutions = 1
[wear]
steps = 3
a_impact = 1.0
a_abrasion = 0.5
rate = 2.0e-8
y_min = -0.01
energies = "surrogate"
surrogate = "{}"
[output]
file = "unused.h5"
)",
                                             length, profile, surrogate);
}

std::string surrogate_text(Real a, Real b, Real c, Real e_imp, Real e_abr, Real length) {
    return fmt::format("a = {}\nb = {}\nc = {}\nenergy_per_step_J = {}\n"
                       "[abrasion]\na = {}\nb = {}\nc = {}\nenergy_per_step_J = {}\n"
                       "[calibration]\nlength_m = {}\nwindow_s = 2.0\n",
                       a, b, c, e_imp, 0.5 * a, 2 * b, -c, e_abr, length);
}

/// A stand-in profile update whose result is known: removes V_i / (ds_i L) from the two nodes of
/// cell i, half each (a flat cell keeps its shape), and records every problem it was given.
struct RecordingSolver {
    std::vector<sim::WearProblem>* seen;
    sim::WearOutcome operator()(const sim::WearProblem& p) const {
        seen->push_back(p);
        const liner::LifterGrid& g = *p.grid;
        sim::WearOutcome o;
        o.heights = g.h;
        o.removed = p.volume;
        o.converged = true; // an exact update
        o.converged_reason = "CONVERGED_EXACT";
        for (int i = 0; i < g.n(); ++i) {
            const Real ds = g.s[g.index(i + 1, 0)] - g.s[g.index(i, 0)];
            const Real depth = p.volume[static_cast<std::size_t>(i)] / (ds * p.length);
            for (int j = 0; j < 2; ++j) {
                o.heights[g.index(i, j)] -= 0.5 * depth;
                o.heights[g.index(i + 1, j)] -= 0.5 * depth;
            }
        }
        return o;
    }
};

} // namespace

TEST_CASE("surrogate wear: the model's energies on the current divisions drive each step, and "
          "the result has the DEM cycle's layout",
          "[wear][surrogate][run]") {
    const int size = world_size();
    const fs::path dir = fs::current_path();
    const fs::path prof = dir / fmt::format("surr_tri_np{}.csv", size);
    const fs::path model = dir / fmt::format("surr_tri_np{}.toml", size);
    const fs::path cs = dir / fmt::format("surr_tri_np{}.toml.case", size);
    // a triangular lifter: rising face, falling face
    write_file(prof, "s_cm,h_cm\n0,0.5\n1,1.5\n2,2.5\n3,3.5\n4,2.5\n5,1.5\n6,0.5\n");
    const Real L = 0.04, e_imp = 50.0, e_abr = 20.0;
    // calibrated on a slice half as long: the case's energy per step is twice the file's
    write_file(model, surrogate_text(0.8, 1.5, 0.9, e_imp, e_abr, L / 2));
    write_file(cs, case_text(prof.string(), model.string(), L));
    const io::CaseSpec c = io::load_case(cs);
    std::vector<sim::WearProblem> seen;
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = RecordingSolver{&seen};
    opt.output = dir / fmt::format("surr_tri_np{}.h5", size);
    sim::run_case(MPI_COMM_WORLD, c, opt);
    REQUIRE(seen.size() == 3);

    wear::PowerExpFit fi, fa;
    fi.a = 0.8, fi.b = 1.5, fi.c = 0.9;
    fa.a = 0.4, fa.b = 3.0, fa.c = -0.9;
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    CHECK(f.attr_int64("/wear", "steps") == 3);
    CHECK(f.attr_string("/wear", "energies") == "surrogate");
    CHECK_FALSE(f.exists("/particles"));
    for (int k = 0; k < 3; ++k) {
        const std::string g = fmt::format("/wear/step_{:03}", k);
        const std::vector<Real> h = f.read_double(g + "/height"), s = f.read_double(g + "/s");
        REQUIRE(h.size() == 14);
        // the expected energies from the geometry of this step, computed here
        const wear::DivisionFeatures feat = wear::division_features(s, h, 6, 1);
        Real yi = 0, ya = 0;
        for (std::size_t q = 0; q < 6; ++q)
            yi += wear::predict(fi, feat.x1[q], feat.x2[q]),
                ya += wear::predict(fa, feat.x1[q], feat.x2[q]);
        const std::vector<Real> ei = f.read_double(g + "/impact_energy");
        const std::vector<Real> ea = f.read_double(g + "/abrasion_energy");
        const std::vector<Real> V = f.read_double(g + "/predicted_volume");
        Real sum_i = 0;
        for (std::size_t q = 0; q < 6; ++q) {
            const Real xi = 2 * e_imp * wear::predict(fi, feat.x1[q], feat.x2[q]) / yi;
            const Real xa = 2 * e_abr * wear::predict(fa, feat.x1[q], feat.x2[q]) / ya;
            CHECK(ei[q] == Approx(xi).epsilon(1e-12));
            CHECK(ea[q] == Approx(xa).epsilon(1e-12));
            CHECK(V[q] == Approx(2.0e-8 * (xi + 0.5 * xa)).epsilon(1e-12));
            CHECK(seen[static_cast<std::size_t>(k)].volume[q] == V[q]);
            sum_i += ei[q];
        }
        CHECK(sum_i == Approx(2 * e_imp));
        // the leading (rising) face takes more impact than the trailing one at the same height
        CHECK(ei[0] > ei[5]);
        // the next step starts from the solver's heights
        const std::vector<Real> next = f.read_double(fmt::format("/wear/step_{:03}/height", k + 1));
        for (std::size_t q = 0; q < next.size(); ++q) CHECK(next[q] < h[q]);
        CHECK(f.attr_double(g, "rate_m3_per_J") == 2.0e-8);
        CHECK_FALSE(f.has_attr(g, "power_W"));
    }
    CHECK(f.read_double("/cells/s_nodes").size() == 7);
}

TEST_CASE("surrogate wear through the TAO update: a uniform map on a flat lifter lowers it by "
          "the known depth every step",
          "[wear][surrogate][run]") {
    const int size = world_size();
    const fs::path dir = fs::current_path();
    const fs::path prof = dir / fmt::format("surr_flat_np{}.csv", size);
    const fs::path model = dir / fmt::format("surr_flat_np{}.toml", size);
    const fs::path cs = dir / fmt::format("surr_flat_np{}.toml.case", size);
    write_file(prof, "s_cm,h_cm\n0,2\n0.5,2\n1,2\n1.5,2\n2,2\n2.5,2\n3,2\n3.5,2\n4,2\n");
    const Real L = 0.04, e_imp = 40.0, e_abr = 10.0;
    // b and c do not matter on a flat top (X1 = 1, X2 = 0): every division gets E / 8
    write_file(model, surrogate_text(0.7, 1.2, 0.4, e_imp, e_abr, L));
    write_file(cs, case_text(prof.string(), model.string(), L));
    const io::CaseSpec c = io::load_case(cs);
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = apps::solve_profile;
    opt.output = dir / fmt::format("surr_flat_np{}.h5", size);
    sim::run_case(MPI_COMM_WORLD, c, opt);
    // V = W (E_i + 0.5 E_a) over the whole top, width 0.04 m, length L
    const Real depth = 2.0e-8 * (e_imp + 0.5 * e_abr) / (0.04 * L);
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    for (int k = 0; k <= 3; ++k) {
        const std::vector<Real> h = f.read_double(fmt::format("/wear/step_{:03}/height", k));
        for (Real y : h) CHECK(y == Approx(0.02 - k * depth).epsilon(1e-7));
    }
    const std::vector<Real> V = f.read_double("/wear/step_000/predicted_volume");
    const std::vector<Real> Vr = f.read_double("/wear/step_000/removed_volume");
    for (std::size_t q = 0; q < V.size(); ++q) CHECK(Vr[q] == Approx(V[q]).epsilon(1e-6));
}

TEST_CASE("surrogate wear: bad input is refused with the file and key", "[wear][surrogate][run]") {
    const int size = world_size();
    const fs::path dir = fs::current_path();
    const fs::path prof = dir / fmt::format("surr_bad_np{}.csv", size);
    const fs::path model = dir / fmt::format("surr_bad_np{}.toml", size);
    const fs::path cs = dir / fmt::format("surr_bad_np{}.toml.case", size);
    write_file(prof, "s_cm,h_cm\n0,1\n1,2\n2,1\n");
    write_file(model, "a = 1\nb = 1\nc = 0\n"); // no energy_per_step_J
    write_file(cs, case_text(prof.string(), model.string(), 0.04));
    const io::CaseSpec c = io::load_case(cs);
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = apps::solve_profile;
    opt.output = dir / fmt::format("surr_bad_np{}.h5", size);
    CHECK_THROWS_WITH(sim::run_case(MPI_COMM_WORLD, c, opt), Contains("energy_per_step_J"));
    opt.resume = dir / "x.ckpt.h5";
    CHECK_THROWS_WITH(sim::run_case(MPI_COMM_WORLD, c, opt), Contains("--resume"));
    // the loader: a surrogate file that does not exist, or one without energies = "surrogate"
    const std::string t = case_text(prof.string(), (dir / "no_such.toml").string(), 0.04);
    CHECK_THROWS_WITH(io::parse_case_string(t, "c.toml"), Contains("wear.surrogate"));
    std::vector<io::Override> dem{io::parse_override("wear.energies=dem")};
    CHECK_THROWS_WITH(io::load_case(cs, dem), Contains("only with wear.energies"));
    std::vector<io::Override> other{io::parse_override("wear.energies=fast")};
    CHECK_THROWS_WITH(io::load_case(cs, other), Contains("\"dem\", \"surrogate\""));
}
