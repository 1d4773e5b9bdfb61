// Stability stress tests (issue 7, docs/robustness.md): a time step past the stability limit
// blows up and the run stops with a clear message, the last good checkpoint is kept and named,
// and the failing state goes to a diagnostic dump; balls outside the mill are reported with
// their count and where they are, never silently lost.
#include <catch2/catch.hpp>
#include <hdf5.h>

#include "stress_support.hpp"
#include <limits>
#include <string>

using namespace mw;
using namespace mw::stress;

namespace {

/// Runs the case and returns the RunFailure message ("" if the run finished).
std::string failure_of(const io::CaseSpec& c, const sim::RunOptions& opt) {
    try {
        sim::run_case(MPI_COMM_WORLD, c, opt);
    } catch (const sim::Interrupted&) {
        throw;
    } catch (const RunFailure& e) {
        return e.what();
    }
    return {};
}

/// Rank 0 rewrites a [N, 3] dataset of a checkpoint in place (serial HDF5) with `edit`.
template <class Edit> void edit_checkpoint(const fs::path& ck, const char* dataset, Edit edit) {
    if (world_rank() == 0) {
        const hid_t f = H5Fopen(ck.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        REQUIRE(f >= 0);
        const hid_t d = H5Dopen2(f, dataset, H5P_DEFAULT);
        REQUIRE(d >= 0);
        std::vector<double> x(900);
        REQUIRE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x.data()) >= 0);
        edit(x);
        REQUIRE(H5Dwrite(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, x.data()) >= 0);
        H5Dclose(d);
        H5Fclose(f);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

} // namespace

TEST_CASE("a time step past the stability limit stops the run with exit-1 diagnostics",
          "[stress][blowup]") {
    // Velocity Verlet on a linear contact is stable for omega dt < 2, omega = sqrt(k/m_eff):
    // ball-ball (m_eff = m/2) needs dt_fraction < 1/sqrt(2) = 0.707, ball-wall dt_fraction < 1.
    // Measured on this mill (docs/robustness.md): 0.62 grows its energy until the watch stops it
    // (the dashpot makes the limit lower than the undamped one; 2026-12-25: 0.69 to 1.4 times
    // the energy scale by step 440 to 600, limit 0.5, where 0.6 reaches 0.51 to 0.58 or stays
    // below on 1 rank: at the watch's limit, so any change of the trajectories flips it), 1.0
    // and 1.5 overlap beyond half a radius within a hundred steps.
    for (const double f : {0.62, 1.0, 1.5}) {
        DYNAMIC_SECTION("dt_fraction " << f) {
            const io::CaseSpec c = moys({"output.checkpoint_every=20"});
            sim::RunOptions opt;
            opt.progress = false;
            opt.force_dt_fraction = f;
            opt.output = fresh_output("blowup_" + std::to_string(static_cast<int>(10 * f + 0.5)));
            const std::string msg = failure_of(c, opt);
            INFO(msg);
            REQUIRE_FALSE(msg.empty()); // it did not finish
            CHECK(msg.find("unstable at step") != std::string::npos);
            if (f < 1.0) CHECK(msg.find("the energy balance gained") != std::string::npos);
            if (f >= 1.0) CHECK(msg.find("largest overlap") != std::string::npos);
            CHECK(msg.find("rerun with a smaller time step, e.g. scene.dt_fraction = ") !=
                  std::string::npos);
            // the last good checkpoint is kept, named, readable, and before the failure
            const fs::path ck = sim::checkpoint_path(opt.output);
            CHECK(msg.find("last good checkpoint: " + ck.string()) != std::string::npos);
            REQUIRE(fs::exists(ck));
            const auto cf = output::H5File::open_read(MPI_COMM_WORLD, ck);
            // the failing state, for inspection
            const fs::path dump = sim::failure_dump_path(opt.output);
            CHECK(msg.find(dump.string()) != std::string::npos);
            REQUIRE(fs::exists(dump));
            const auto df = output::H5File::open_read(MPI_COMM_WORLD, dump);
            CHECK(df.attr_string("/failure", "reason").find("unstable") != std::string::npos);
            CHECK(df.attr_int64("/failure", "step") > cf.attr_int64("/meta", "step"));
            CHECK(df.read_double("/particles/position").size() == 900);
            CHECK(df.read_int64("/particles/flag").size() == 300);
            CHECK_FALSE(fs::exists(opt.output)); // no result from a run that blew up
        }
    }
}

TEST_CASE("without a checkpoint the message says so", "[stress][blowup]") {
    const io::CaseSpec c = moys({});
    sim::RunOptions opt;
    opt.progress = false;
    opt.force_dt_fraction = 2.0;
    opt.output = fresh_output("blowup_nockpt");
    const std::string msg = failure_of(c, opt);
    INFO(msg);
    CHECK(msg.find("no checkpoint was written before (output.checkpoint_every = 0)") !=
          std::string::npos);
    CHECK(fs::exists(sim::failure_dump_path(opt.output)));
}

TEST_CASE("balls outside the mill are counted and located, never silently lost",
          "[stress][escape]") {
    const io::CaseSpec c = moys({});
    sim::RunOptions opt;
    opt.progress = false;
    opt.output = fresh_output("escape");
    opt.stop_after = 2000; // the charge has fallen onto the shell
    sim::run_case(MPI_COMM_WORLD, c, opt);
    const fs::path ck = sim::checkpoint_path(opt.output);
    REQUIRE(fs::exists(ck));
    // Put ball 5 outside the shell at the 3 o'clock position (90 degrees from the top in the
    // direction of rotation: x = -R - 2 cm) and ball 7 past the end wall z = L, as balls
    // that got through a gap would be.
    const double R = 0.5 * c.mill->diameter, L = c.mill->length;
    edit_checkpoint(ck, "/particles/position", [&](std::vector<double>& x) {
        x[3 * 5] = -(R + 0.02);
        x[3 * 5 + 1] = 0;
        x[3 * 5 + 2] = 0.5 * L;
        x[3 * 7 + 2] = L + 0.05;
    });
    sim::RunOptions r = opt;
    r.stop_after = 0;
    r.resume = ck;
    r.output = fresh_output("escape_resumed");
    const std::string msg = failure_of(c, r);
    INFO(msg);
    REQUIRE_FALSE(msg.empty());
    CHECK(msg.find("2 ball(s) outside the mill") != std::string::npos);
    CHECK(msg.find("ball 5 at 90.0 deg") != std::string::npos);
    CHECK(msg.find("ball 7 at") != std::string::npos);
    CHECK(msg.find("z = 0.07") != std::string::npos); // L + 5 cm, less a step of motion
    // the resumed-from checkpoint is the last good one
    CHECK(msg.find("last good checkpoint: " + ck.string()) != std::string::npos);
    const auto df = output::H5File::open_read(MPI_COMM_WORLD, sim::failure_dump_path(r.output));
    CHECK(df.attr_int64("/failure", "escaped_balls") == 2);
    const auto flag = df.read_int64("/particles/flag");
    CHECK((flag.at(5) & 2) == 2);
    CHECK((flag.at(7) & 2) == 2);
    CHECK(df.dims("/failure/escaped") == std::vector<hsize_t>{2, 5});
}

TEST_CASE("a NaN in the ball state stops the run", "[stress][nan]") {
    const io::CaseSpec c = moys({});
    sim::RunOptions opt;
    opt.progress = false;
    opt.output = fresh_output("nan");
    opt.stop_after = 500;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    const fs::path ck = sim::checkpoint_path(opt.output);
    edit_checkpoint(ck, "/particles/velocity", [](std::vector<double>& v) {
        v[3 * 9 + 1] = std::numeric_limits<double>::quiet_NaN();
    });
    sim::RunOptions r = opt;
    r.stop_after = 0;
    r.resume = ck;
    r.output = fresh_output("nan_resumed");
    const std::string msg = failure_of(c, r);
    INFO(msg);
    CHECK(msg.find("unstable at step") != std::string::npos);
    // the NaN spreads through the contacts of ball 9 until the next check (a rebuild, or at
    // most 1,000 steps), then every ball it reached is counted
    CHECK(msg.find("ball(s) with a NaN or infinite position or velocity") != std::string::npos);
    const auto df = output::H5File::open_read(MPI_COMM_WORLD, sim::failure_dump_path(r.output));
    CHECK(df.attr_int64("/failure", "non_finite_balls") >= 1);
    CHECK((df.read_int64("/particles/flag").at(9) & 1) == 1);
}
