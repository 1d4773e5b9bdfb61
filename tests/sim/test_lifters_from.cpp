// Chained runs (lifters.from = "RESULT.h5:STEP", `millwear run --lifters-from`): a run that
// starts from a stored wear step starts from its heights bit for bit, operators apply after
// reading, and the profile's age comes from the file's service hours.
#define CATCH_CONFIG_EXTERNAL_INTERFACES // for the PETSc listener (one session per test run)
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/lifters.hpp"
#include "millwear/sim/run.hpp"

#include <catch2/catch.hpp>
#include <hdf5.h>
#include <mpi.h>

#include "../optimise/petsc_listener.hpp"
#include "profile_solver.hpp"
#include <filesystem>

using namespace mw;
namespace fs = std::filesystem;

namespace {

const fs::path mill60 = fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml";

/// 400 balls, windows of 0.03 + 0.03 rev; `wear_steps` > 0 adds a wear cycle.
std::vector<io::Override> tiny(int wear_steps, const std::vector<std::string>& more) {
    std::vector<std::string> sets{"charge.count=400", "run.settle_revolutions=0.03",
                                  "run.record_revolutions=0.03"};
    if (wear_steps > 0)
        sets.insert(sets.end(), {"wear.steps=" + std::to_string(wear_steps), "wear.a_impact=1.0",
                                 "wear.a_abrasion=0.1", "wear.target_area_fraction=0.2"});
    sets.insert(sets.end(), more.begin(), more.end());
    std::vector<io::Override> o;
    for (const auto& s : sets) o.push_back(io::parse_override(s));
    return o;
}

std::string name(const char* what, int size) {
    return (fs::current_path() / (std::string(what) + "_np" + std::to_string(size) + ".h5"))
        .string();
}

void run(const std::vector<io::Override>& o, const std::string& out) {
    sim::RunOptions opt;
    opt.progress = false;
    opt.solver = apps::solve_profile;
    opt.output = out;
    sim::run_case(MPI_COMM_WORLD, io::load_case(mill60, o), opt);
}

} // namespace

TEST_CASE("a run from a stored wear step starts from its heights bit for bit; the age of a "
          "stored profile; bad steps and files",
          "[lifters][from][wear]") {
    int rank = 0, size = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &rank);
    MPI_Comm_size(MPI_COMM_WORLD, &size);
    const std::string a = name("chain_a", size);
    run(tiny(2, {}), a);
    const auto fa = output::H5File::open_read(MPI_COMM_WORLD, a);
    const std::vector<double> h1 = fa.read_double("/wear/step_001/height");
    const std::vector<double> s1 = fa.read_double("/wear/step_001/s");
    const std::vector<double> h2 = fa.read_double("/wear/step_002/height");
    CHECK(fa.attr_double("/summary", "start_service_hours") == 0.0);

    // from the middle step, one more wear step
    const std::string b = name("chain_b", size);
    run(tiny(1, {"lifters.from=" + a + ":1"}), b);
    const auto fb = output::H5File::open_read(MPI_COMM_WORLD, b);
    const std::vector<double> hb = fb.read_double("/wear/step_000/height");
    REQUIRE(hb.size() == h1.size());
    for (std::size_t q = 0; q < hb.size(); ++q) CHECK(hb[q] == h1[q]);
    const std::vector<double> sb = fb.read_double("/wear/step_000/s");
    for (std::size_t q = 0; q < sb.size(); ++q) CHECK(sb[q] == s1[q]);
    CHECK(fb.attr_string("/summary", "lifters_from") == a + ":1");
    CHECK(fb.attr_int64("/summary", "lifters_from_step") == 1);
    CHECK(fb.attr_double("/summary", "start_service_hours") == 0.0);
    // the chained run wore the stored lifter further
    const std::vector<double> hb1 = fb.read_double("/wear/step_001/height");
    double lost = 0;
    for (std::size_t q = 0; q < hb1.size(); ++q) {
        CHECK(hb1[q] <= hb[q] + 1e-12);
        lost += hb[q] - hb1[q];
    }
    CHECK(lost > 0);

    // "last": the profile after the last step, then an operator on it (a DEM run without wear:
    // its final heights are those it started with)
    const std::string c = name("chain_c", size);
    run(tiny(0, {"lifters.from=" + a + ":last",
                 "lifters.operators=[{type = \"raise\", height = 0.001}]"}),
        c);
    const auto fc = output::H5File::open_read(MPI_COMM_WORLD, c);
    const std::vector<double> hc = fc.read_double("/cells/height");
    REQUIRE(hc.size() == h2.size());
    for (std::size_t q = 0; q < hc.size(); ++q) CHECK(hc[q] == h2[q] + 0.001);
    CHECK(fc.attr_int64("/summary", "lifters_from_step") == 2);
    CHECK(fc.attr_string("/summary", "lifter_operators") == "lifters.operators.0: raise 0.001 m");

    // a file whose steps carry service hours (cumulative at the end of each step)
    const std::string with_hours = name("chain_hours_attr", size);
    if (rank == 0) {
        fs::copy_file(a, with_hours, fs::copy_options::overwrite_existing);
        const hid_t f = H5Fopen(with_hours.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        REQUIRE(f >= 0);
        const hid_t sp = H5Screate(H5S_SCALAR);
        const double hours = 1234.5;
        // a run without real time writes NaN hours (read as not given): replace them
        if (H5Aexists_by_name(f, "/wear/step_000", "service_hours", H5P_DEFAULT) > 0)
            H5Adelete_by_name(f, "/wear/step_000", "service_hours", H5P_DEFAULT);
        const hid_t at = H5Acreate_by_name(f, "/wear/step_000", "service_hours", H5T_NATIVE_DOUBLE,
                                           sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        H5Awrite(at, H5T_NATIVE_DOUBLE, &hours);
        H5Aclose(at);
        H5Sclose(sp);
        H5Fclose(f);
    }
    MPI_Barrier(MPI_COMM_WORLD);
    const sim::StoredProfile p1 = sim::read_wear_step(with_hours, 1);
    CHECK(p1.service_hours_given);
    CHECK(p1.service_hours == 1234.5); // the end of step 0 is the age of the profile of step 1
    const sim::StoredProfile p0 = sim::read_wear_step(with_hours, 0);
    CHECK(p0.service_hours_given); // the run's own starting age, /summary start_service_hours
    CHECK(p0.service_hours == 0.0);
    const sim::StoredProfile last = sim::read_wear_step(a, std::nullopt);
    CHECK(last.step == 2);
    CHECK(last.steps == 2);
    CHECK_FALSE(last.service_hours_given); // a's steps have NaN hours (no real time)
    CHECK(last.service_hours == 0.0);

    try {
        (void)sim::read_wear_step(a, 3);
        FAIL("no InputError");
    } catch (const InputError& e) {
        CHECK(e.key() == "lifters.from");
        CHECK_THAT(std::string(e.what()), Catch::Contains("step_002"));
    }
    // a result without wear steps (c), a file that is not there, a step that is not a number
    try {
        (void)sim::read_wear_step(c, 0);
        FAIL("no InputError");
    } catch (const InputError& e) {
        CHECK(e.key() == "/wear");
    }
    for (const std::string& bad : {a + "x:0", a + ":one", a + ":-1", a}) {
        try {
            (void)io::load_case(mill60, tiny(1, {"lifters.from=" + bad}));
            FAIL("no InputError for " + bad);
        } catch (const InputError& e) {
            INFO(e.what());
            CHECK(e.key() == "lifters.from");
        }
    }
}
