// Wear laws in real operating time (docs/wear.md §6): a law calibrated on one synthetic case
// predicts another's known loss, adaptive steps converge, each life criterion stops the run at
// its interpolated time, and a bad law file is refused naming the file and key. No DEM: the
// surrogate energies of a hand-built model with known totals, and a stand-in profile update
// whose result is known.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/calibrate.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/wear_life.hpp"

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "case_text.hpp"
#include "mpi_world.hpp"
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

fs::path here(const std::string& name) {
    return fs::current_path() / fmt::format("law_np{}_{}", world_size(), name);
}

/// A small mill whose lifters wear with the surrogate energies of `model` (no DEM) under the
/// [wear] lines given.
std::string case_text(const std::string& profile, const std::string& model, Real length,
                      const std::string& wear) {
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
y_min = -0.01
energies = "surrogate"
surrogate = "{}"
{}
[output]
file = "unused.h5"
)",
                                             length, profile, model, wear);
}

/// The semi-empirical model with the given energies per window of `window_s` seconds over
/// `length` (on a flat top every division gets E / n whatever a, b, c).
std::string model_text(Real e_imp, Real e_abr, Real length, Real window_s) {
    return fmt::format("a = 0.8\nb = 1.5\nc = 0.9\nenergy_per_step_J = {}\n"
                       "[abrasion]\na = 0.4\nb = 3.0\nc = -0.9\nenergy_per_step_J = {}\n"
                       "[calibration]\nlength_m = {}\nwindow_s = {}\n",
                       e_imp, e_abr, length, window_s);
}

/// A stand-in profile update with a known result: removes V_i / (ds_i L) from the two nodes of
/// cell i, half each, and reports V' = V.
sim::WearOutcome half_each(const sim::WearProblem& p) {
    const liner::LifterGrid& g = *p.grid;
    sim::WearOutcome o;
    o.heights = g.h;
    o.removed = p.volume;
    o.converged = true;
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

/// A stand-in update that keeps a flat lifter flat: every node down by sum V / (width L).
sim::WearOutcome flat_drop(const sim::WearProblem& p) {
    const liner::LifterGrid& g = *p.grid;
    sim::WearOutcome o;
    o.heights = g.h;
    o.removed = p.volume;
    o.converged = true;
    o.converged_reason = "CONVERGED_EXACT";
    Real sum = 0;
    for (Real v : p.volume) sum += v;
    const Real width = g.s[g.index(g.n(), 0)] - g.s[g.index(0, 0)];
    for (Real& h : o.heights) h -= sum / (width * p.length);
    return o;
}

const char* kFlat = "s_cm,h_cm\n0,2\n0.5,2\n1,2\n1.5,2\n2,2\n2.5,2\n3,2\n3.5,2\n4,2\n";
const char* kTriangle = "s_cm,h_cm\n0,0.5\n1,1.5\n2,2.5\n3,3.5\n4,2.5\n5,1.5\n6,0.5\n";

struct Case {
    io::CaseSpec spec;
    fs::path out;
};

/// Writes the profile, model and case files of a synthetic case and loads it.
Case make_case(const std::string& name, const char* profile, Real L, Real e_imp, Real e_abr,
               Real window_s, const std::string& wear) {
    const fs::path prof = here(name + ".csv"), model = here(name + "_model.toml"),
                   cs = here(name + ".toml");
    write_file(prof, profile);
    write_file(model, model_text(e_imp, e_abr, L, window_s));
    write_file(cs, case_text(prof.string(), model.string(), L, wear));
    return Case{io::load_case(cs), here(name + ".h5")};
}

sim::RunOptions options(const fs::path& out) {
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = half_each;
    opt.output = out;
    return opt;
}

constexpr Real W_true = 1e-13; // m^3/J of weighted energy in real time

} // namespace

TEST_CASE("a law calibrated on one synthetic case predicts another case's known loss",
          "[wear][law]") {
    // Case A: a flat lifter, 2 cm x 4 cm x 4 cm (V_0 = 3.2e-5 m^3), 40 J impact and 10 J
    // abrasion per 2 s window: weighted power (40 + 0.5 * 10) / 2 = 22.5 J/s. With W_true it
    // loses 30 % of its volume in 0.3 V_0 / (W_true 22.5 J/s 3600 s/h) = 1185.2 h: the
    // "measured life". Calibrated with a trial W 10 times too large, adaptive steps.
    const std::string law_lines = "steps = 40\n[wear.law]\nmaterial = \"test steel\"\n"
                                  "W = 1e-12\nW_unit = \"m^3/J\"\na_impact = 1.0\n"
                                  "a_abrasion = 0.5\n";
    Case a = make_case("cal_a", kFlat, 0.04, 40.0, 10.0, 2.0, law_lines);
    const Real V0a = 0.02 * 0.04 * 0.04, Pa = 22.5;
    const Real life = 0.3 * V0a / (W_true * Pa * 3600.0);
    sim::CalibrationRequest req;
    sim::parse_measured("volume_fraction=0.3", req);
    req.life_hours = life;
    req.trial_W = 1e-12;
    const io::WearLaw law = sim::calibrate_law(MPI_COMM_WORLD, a.spec, req, options(a.out));
    CHECK(law.W == Approx(W_true).epsilon(1e-9));
    CHECK(law.cal_trial_hours == Approx(life * W_true / 1e-12).epsilon(1e-9));
    CHECK(law.material == "test steel");
    CHECK(law.cal_measured == "volume_fraction");
    CHECK(law.a_abrasion == 0.5);

    // Case B, other lifter, length, energies and window: a triangle (V_0 from its trapezoids),
    // 70 J + 30 J per 3 s window (28.33 J/s), with the written law file and fixed 500 h steps.
    const fs::path law_file = here("cal.law.toml");
    write_file(law_file, io::wear_law_toml(law));
    Case b = make_case(
        "cal_b", kTriangle, 0.03, 70.0, 30.0, 3.0,
        fmt::format("steps = 4\nhours_per_step = 500\nlaw = \"{}\"\n", law_file.string()));
    REQUIRE(b.spec.wear->scaling == io::WearScaling::law);
    CHECK(b.spec.wear->law->W == Approx(W_true).epsilon(1e-6)); // the file's 7 digits
    sim::run_case(MPI_COMM_WORLD, b.spec, options(b.out));
    const Real V0b = 0.01 * (1 + 2 + 3 + 3 + 2 + 1) * 0.01 * 0.03, Pb = (70.0 + 0.5 * 30.0) / 3;
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, b.out);
    for (int k = 0; k < 4; ++k) {
        const std::string g = fmt::format("/wear/step_{:03}", k);
        const Real t = 500.0 * (k + 1);
        CHECK(f.attr_double(g, "service_hours") == Approx(t));
        CHECK(f.attr_double(g, "volume_lost_fraction") ==
              Approx(W_true * Pb * 3600.0 * t / V0b).epsilon(1e-6));
    }
    CHECK(f.attr_string("/wear", "law_material") == "test steel");
    CHECK(std::isnan(f.attr_double("/wear", "life_hours"))); // no [wear.life]
}

TEST_CASE("adaptive steps: the life converges as the step depth shrinks, and no step removes "
          "more than its depth",
          "[wear][law]") {
    // A triangle worn by the model's shape-dependent energies: the hours at which the highest
    // point is down from 35 to 20 mm, for steps of at most 4, 2, 1, 0.5 mm.
    std::vector<Real> lives;
    for (const Real d : {0.004, 0.002, 0.001, 0.0005}) {
        Case c = make_case(fmt::format("adapt_{}", d * 1e4), kTriangle, 0.03, 70.0, 30.0, 3.0,
                           fmt::format("steps = 200\nmax_depth_per_step = {}\n[wear.law]\n"
                                       "material = \"m\"\nW = 1e-13\nW_unit = \"m^3/J\"\n"
                                       "a_impact = 1.0\na_abrasion = 0.5\n[wear.life]\n"
                                       "max_height = 0.02\n",
                                       d));
        sim::run_case(MPI_COMM_WORLD, c.spec, options(c.out));
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, c.out);
        const std::int64_t n = f.attr_int64("/wear", "steps");
        for (std::int64_t k = 0; k < n; ++k) {
            const Real drop = f.attr_double(fmt::format("/wear/step_{:03}", k), "max_depth_m");
            CHECK(drop <= 1.02 * d * (1 + 1e-12));
            if (k + 1 < n) CHECK(drop >= 0.5 * d * (1 - 1e-12)); // the last step may be cut
        }
        lives.push_back(f.attr_double("/wear", "life_hours"));
        INFO(fmt::format("max depth {} mm: {} steps, life {} h", 1000 * d, n, lives.back()));
        CHECK(std::isfinite(lives.back()));
    }
    INFO(fmt::format("lives {} {} {} {}", lives[0], lives[1], lives[2], lives[3]));
    const Real d1 = std::abs(lives[1] - lives[0]), d2 = std::abs(lives[2] - lives[1]),
               d3 = std::abs(lives[3] - lives[2]);
    CHECK(lives[0] < lives[1]); // monotone, and each halving changes it less
    CHECK(lives[1] < lives[2]);
    CHECK(lives[2] < lives[3]);
    CHECK(d2 < d1);
    CHECK(d3 < 0.6 * d2);
    CHECK(d3 < 1e-3 * lives[3]);
}

TEST_CASE("each life criterion ends the run at its time, interpolated within the step",
          "[wear][law]") {
    // The flat lifter of the first test, W_true, fixed 100 h steps, an update that keeps it
    // flat (so the model's energies stay E / 8 per division): every node goes down by
    // W 22.5 3600 / (0.04 0.04) = 5.0625e-6 m per hour, and the volume lost grows by
    // W 22.5 3600 / V_0 per hour.
    const Real rate = W_true * 22.5 * 3600 / (0.04 * 0.04), V0 = 0.02 * 0.04 * 0.04;
    const Real vol = W_true * 22.5 * 3600 / V0;
    struct Crit {
        std::string key;
        Real value, hours;
        std::string text;
    };
    const std::vector<Crit> crits = {
        {"max_height", 0.018, 0.002 / rate, "max height limit 18 mm"},
        {"min_thickness", 0.025, (0.02 + 0.01 - 0.025) / rate, "minimum thickness 25 mm"},
        {"area_fraction", 0.15, 0.15 / vol, "area loss 15 %"},
        {"volume_fraction", 0.2, 0.2 / vol, "volume loss 20 %"},
    };
    for (const Crit& k : crits) {
        INFO(k.key);
        Case c = make_case("life_" + k.key, kFlat, 0.04, 40.0, 10.0, 2.0,
                           fmt::format("steps = 40\nhours_per_step = 100\n[wear.law]\n"
                                       "material = \"m\"\nW = {}\nW_unit = \"m^3/J\"\n"
                                       "a_impact = 1.0\na_abrasion = 0.5\n[wear.life]\n{} = {}\n",
                                       W_true, k.key, k.value));
        sim::RunOptions opt = options(c.out);
        opt.solver = flat_drop;
        sim::run_case(MPI_COMM_WORLD, c.spec, opt);
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, c.out);
        CHECK(f.attr_double("/wear", "life_hours") == Approx(k.hours).epsilon(1e-9));
        const auto step = static_cast<std::int64_t>(std::ceil(k.hours / 100));
        CHECK(f.attr_int64("/wear", "steps") == step); // stopped in the step that met it
        CHECK_THAT(f.attr_string("/wear", "life_criterion"),
                   Contains(k.text) && Contains(fmt::format("during step {}", step)));
        CHECK_THAT(f.attr_string("/wear", "life_line"), Contains("lifter life: "));
    }
}

TEST_CASE("power and shoulder drops: interpolated between the windows that bracket them",
          "[wear][law]") {
    // Windows measure the profile at the start of their step: steps of 1000 h, power 100, 96,
    // 90, 84 kW at 0, 1000, 2000, 3000 h; a 12 % drop (88 kW) is reached at 2000 + 2/6 1000 h.
    std::vector<sim::WearStepRecord> st(4);
    const Real power[] = {100e3, 96e3, 90e3, 84e3}, shoulder[] = {260, 258, 255, 250};
    for (std::size_t k = 0; k < st.size(); ++k) {
        st[k].hours = 1000;
        st[k].service_hours = 1000.0 * static_cast<Real>(k + 1);
        st[k].power = power[k];
        st[k].shoulder = shoulder[k];
        st[k].max_height_before = st[k].max_height_after = 0.1;
        st[k].min_thickness_before = st[k].min_thickness_after = 0.1;
    }
    io::LifeSpec l;
    l.power_drop = 0.12;
    sim::LifeResult r = sim::find_life(l, st, 0);
    CHECK(r.hours == Approx(2000 + 1000.0 / 3));
    CHECK(r.criterion == "power drop 12 %");
    CHECK(r.when == "between the windows of steps 3 and 4");
    l = io::LifeSpec{};
    l.shoulder_drop = 4.0; // 260 -> 256 deg: between 258 (1000 h) and 255 (2000 h)
    r = sim::find_life(l, st, 0);
    CHECK(r.hours == Approx(1000 + 1000 * 2.0 / 3));
    l.power_drop = 0.5; // never: the shoulder still decides
    r = sim::find_life(l, st, 0);
    CHECK(r.criterion == "shoulder drop 4 deg");
    l = io::LifeSpec{};
    l.power_drop = 0.5;
    CHECK_FALSE(sim::find_life(l, st, 0).met());
    CHECK(sim::thousands(57726.4) == "57,726");
    CHECK(sim::thousands(999.6) == "1,000");
    CHECK(sim::thousands(0.8333333) == "0.833");
}

TEST_CASE("a law file with a bad key or unit is refused, naming the file and the key",
          "[wear][law][io]") {
    const std::string good = "material = \"m\"\nW = 2e-13\nW_unit = \"m^3/J\"\na_impact = 1\n"
                             "a_abrasion = 0.1\n";
    const fs::path ok = here("ok.law.toml");
    write_file(ok, good);
    CHECK(io::read_wear_law(ok).W == 2e-13);
    const fs::path mm = here("mm.law.toml");
    write_file(mm, "material = \"m\"\nW = 2e-4\nW_unit = \"mm^3/J\"\n");
    CHECK(io::read_wear_law(mm).W == Approx(2e-13));
    struct Bad {
        std::string name, text, key, why;
    };
    const std::vector<Bad> bad = {
        {"key", good + "Wrate = 1\n", "Wrate", "unknown key"},
        {"unit", "material = \"m\"\nW = 2e-13\nW_unit = \"m3/J\"\n", "W_unit", "mm^3/J"},
        {"nounit", "material = \"m\"\nW = 2e-13\n", "W_unit", "missing"},
        {"negative", "material = \"m\"\nW = -2e-13\nW_unit = \"m^3/J\"\n", "W", "must be"},
        {"calkey", good + "[calibration]\nwhen = 1\n", "calibration.when", "unknown key"},
        {"measured", good + "[calibration]\nmeasured = \"mass\"\n", "calibration.measured",
         "area_fraction"},
    };
    for (const Bad& b : bad) {
        INFO(b.name);
        const fs::path p = here(b.name + ".law.toml");
        write_file(p, b.text);
        try {
            (void)io::read_wear_law(p);
            FAIL("accepted");
        } catch (const InputError& e) {
            CHECK(e.file() == p.string());
            CHECK(e.key() == b.key);
            CHECK_THAT(e.why(), Contains(b.why));
        }
    }
    // a case that includes a bad law names the law file; one with a law gives no weights
    const fs::path prof = here("bad_case.csv");
    write_file(prof, kFlat);
    const fs::path badlaw = here("unit.law.toml");
    try {
        (void)io::parse_case_string(
            case_text(prof.string(), ok.string(), 0.04,
                      fmt::format("steps = 1\nlaw = \"{}\"\n", badlaw.string())),
            "c.toml");
        FAIL("accepted");
    } catch (const InputError& e) {
        CHECK(e.file() == badlaw.string());
        CHECK(e.key() == "W_unit");
    }
    CHECK_THROWS_WITH(
        io::parse_case_string(
            case_text(prof.string(), ok.string(), 0.04,
                      fmt::format("steps = 1\na_impact = 1\nlaw = \"{}\"\n", ok.string())),
            "c.toml"),
        Contains("wear.a_impact") && Contains("the wear law gives the weights"));
    CHECK_THROWS_WITH(
        io::parse_case_string(
            case_text(prof.string(), ok.string(), 0.04,
                      fmt::format("steps = 1\nrate = 1e-9\nlaw = \"{}\"\n", ok.string())),
            "c.toml"),
        Contains("give only one of wear.law"));
    CHECK_THROWS_WITH(io::parse_case_string(case_text(prof.string(), ok.string(), 0.04,
                                                      "steps = 1\nrate = 1e-9\n"
                                                      "hours_per_step = 10\n"),
                                            "c.toml"),
                      Contains("wear.hours_per_step") && Contains("only with wear.law"));
}

TEST_CASE("a run that calibrates W on itself says so, and has no real time", "[wear][law]") {
    Case c = make_case("target", kFlat, 0.04, 40.0, 10.0, 2.0,
                       "steps = 2\na_impact = 1.0\na_abrasion = 0.5\ntarget_area_fraction = 0.1\n");
    sim::run_case(MPI_COMM_WORLD, c.spec, options(c.out));
    const auto f = output::H5File::open_read(MPI_COMM_WORLD, c.out);
    CHECK_THAT(f.attr_string("/wear", "mode"),
               Contains("calibrated on this run") && Contains("predicts nothing"));
    CHECK(std::isnan(f.attr_double("/wear/step_000", "service_hours")));
    CHECK(std::isnan(f.attr_double("/wear", "life_hours")));
    CHECK(f.attr_double("/wear/step_001", "volume_lost_fraction") == Approx(0.1).epsilon(1e-9));
    CHECK_THROWS_WITH(
        io::load_case(here("target.toml"),
                      std::vector<io::Override>{io::parse_override("wear.life.max_height=0.01")}),
        Contains("needs real time"));
}
