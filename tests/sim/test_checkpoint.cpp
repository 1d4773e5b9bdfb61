// Checkpoint and restart (issue 7): a run stopped and resumed on the same number of ranks ends
// bit for bit where the uninterrupted run ends (particles, contact history, booked energies,
// lifter forces, spectra, samplers); resuming on another rank count works.
#include "millwear/io/case.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/particles/store.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/ledger.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/run.hpp"
#include "millwear/sim/scene.hpp"

#include <catch2/catch.hpp>
#include <hdf5.h>
#include <mpi.h>

#include "mpi_world.hpp"
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <type_traits>
#include <vector>

using namespace mw;
using mw::test::world_rank;
using mw::test::world_size;
namespace fs = std::filesystem;

namespace {

/// 300 balls of the Moys mill, with the energy of every ball (output.ball_energies) unless
/// `ball_energies` is false.
io::CaseSpec tiny_moys(std::int64_t checkpoint_every, bool ball_energies = true) {
    std::vector<io::Override> o{
        io::parse_override("charge.count=300"),
        io::parse_override("run.settle_revolutions=0.01"),
        io::parse_override("run.record_revolutions=0.015"),
        io::parse_override("output.checkpoint_every=" + std::to_string(checkpoint_every)),
        io::parse_override("output.timeseries_every=100"),
        io::parse_override("output.trace.ids=[3, 200]"),
        io::parse_override("output.trace.every=50"),
        io::parse_override("output.trajectory_every=400"), // frames on both sides of a stop
    };
    if (ball_energies) o.push_back(io::parse_override("output.ball_energies=true"));
    return io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
}

std::string name(const char* what, int size) {
    return (fs::current_path() / (std::string(what) + "_np" + std::to_string(size) + ".h5"))
        .string();
}

/// Every dataset of a result file that does not measure wall time.
const char* compared[] = {"/particles/final/position",
                          "/particles/final/velocity",
                          "/particles/final/angular_velocity",
                          "/particles/final/impact_energy",
                          "/particles/final/abrasion_energy",
                          "/balls/count",
                          "/balls/impact_energy_per_ball",
                          "/balls/abrasion_energy_per_ball",
                          "/timeseries/torque",
                          "/timeseries/kinetic_energy",
                          "/lifters/force_normal",
                          "/lifters/force_tangential",
                          "/cells/impact_energy",
                          "/cells/abrasion_energy",
                          "/facets/impact_energy",
                          "/pdp/counts",
                          "/spectra/ball_ball_energy",
                          "/spectra/ball_wall_energy",
                          "/trace/rows",
                          "/particles/trajectory/position",
                          "/particles/trajectory/velocity",
                          "/particles/trajectory/angular_velocity",
                          "/particles/trajectory/time"};

/// Run options without progress lines (the tests set output, resume and stop_after).
sim::RunOptions quiet_run() {
    sim::RunOptions o;
    o.progress = false;
    return o;
}

/// Every dataset of `compared` is in both files with the same values, bit for bit (NaN = NaN);
/// with `balls_close`, the ball wear per size class (/balls) to 1e-12 of its values (their
/// sums made in another order: an older checkpoint's class sums are made from its balls').
void check_same_results(const output::H5File& a, const output::H5File& b,
                        bool balls_close = false) {
    for (const char* path : compared) {
        INFO(path);
        REQUIRE(a.exists(path));
        const auto x = a.read_double(path), y = b.read_double(path);
        REQUIRE(x.size() == y.size());
        const bool close = balls_close && std::string(path).rfind("/balls/", 0) == 0;
        std::size_t differ = 0;
        for (std::size_t k = 0; k < x.size(); ++k)
            if (!(x[k] == y[k] || (std::isnan(x[k]) && std::isnan(y[k])) ||
                  (close && std::abs(x[k] - y[k]) <= 1e-12 * std::abs(x[k]))))
                ++differ;
        CHECK(differ == 0);
    }
}

/// Rewrites /history/ids of checkpoint `file` (2 columns: owner, partner) on rank 0 with the
/// plain HDF5 API: `edit` changes the rows in place. True on every rank if it
/// succeeded (no REQUIRE on rank 0 alone: the other ranks wait in the broadcast).
template <class F> bool edit_history_ids(const fs::path& file, F&& edit) {
    int made = 1;
    if (world_rank() == 0) {
        const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        const hid_t d = H5Dopen2(f, "/history/ids", H5P_DEFAULT);
        const hid_t sp = H5Dget_space(d);
        hsize_t dims[2] = {0, 0};
        made &= H5Sget_simple_extent_dims(sp, dims, nullptr) == 2 && dims[0] > 0 ? 1 : 0;
        H5Sclose(sp);
        std::vector<std::int64_t> ids(dims[1] * dims[0]);
        made &= H5Dread(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()) >= 0;
        if (made == 1) edit(ids);
        made &= H5Dwrite(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, ids.data()) >= 0;
        H5Dclose(d);
        made &= H5Fclose(f) >= 0;
    }
    MPI_Bcast(&made, 1, MPI_INT, 0, MPI_COMM_WORLD);
    return made == 1;
}

} // namespace

TEST_CASE("a run stopped and resumed on the same ranks ends bit for bit where it would have",
          "[checkpoint]") {
    const int rank = world_rank(), size = world_size();
    const io::CaseSpec c = tiny_moys(700);
    sim::RunOptions opt = quiet_run();

    opt.output = name("ckpt_whole", size);
    sim::run_case(MPI_COMM_WORLD, c, opt);

    opt.output = name("ckpt_parts", size);
    if (rank == 0) fs::remove(opt.output); // from an earlier run of this test
    MPI_Barrier(MPI_COMM_WORLD);
    opt.stop_after = 2000; // inside the recorded window, not a multiple of checkpoint_every
    sim::run_case(MPI_COMM_WORLD, c, opt);
    REQUIRE_FALSE(fs::exists(opt.output)); // an unfinished run leaves no result
    const fs::path ck = sim::checkpoint_path(opt.output);
    REQUIRE(fs::exists(ck));
    opt.stop_after = 0;
    opt.resume = ck;
    sim::run_case(MPI_COMM_WORLD, c, opt);

    const auto a = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_whole", size));
    const auto b = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_parts", size));
    check_same_results(a, b);
    for (const char* attr : {"power_W", "torque_Nm", "energy_balance_error", "toe_deg"}) {
        INFO(attr);
        const Real x = a.attr_double("/summary", attr), y = b.attr_double("/summary", attr);
        CHECK((x == y || (std::isnan(x) && std::isnan(y))));
    }
    CHECK(a.attr_int64("/summary", "n_steps") == b.attr_int64("/summary", "n_steps"));
}

TEST_CASE("a checkpoint resumes on another number of ranks", "[checkpoint][mpi]") {
    const int rank = world_rank(), size = world_size();
    const io::CaseSpec c = tiny_moys(0);
    sim::RunOptions opt = quiet_run();
    opt.output = name("ckpt_other", size);
    opt.stop_after = 800;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    // resume on rank 0 alone
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);
    if (rank == 0) {
        sim::RunOptions r = opt;
        r.stop_after = 0;
        r.resume = sim::checkpoint_path(opt.output);
        r.output = name("ckpt_other_resumed", size);
        sim::run_case(self, c, r);
        const auto f = output::H5File::open_read(self, r.output);
        CHECK(f.attr_int64("/summary", "n_particles") == 300);
        CHECK(f.attr_int64("/summary", "ranks") == 1);
        CHECK(f.read_double("/particles/final/position").size() == 900);
        // every trajectory frame of the run, those before the checkpoint included
        const auto t = f.read_double("/particles/trajectory/time");
        CHECK(t.size() == static_cast<std::size_t>(f.attr_int64("/summary", "n_steps") / 400 + 1));
        CHECK(t.front() == 0.0);
        CHECK(f.dims("/particles/trajectory/position") == std::vector<hsize_t>{t.size(), 300, 3});
        CHECK(std::abs(f.attr_double("/summary", "energy_balance_error")) < 0.05);
        MPI_Comm_free(&self);
    }
    MPI_Barrier(MPI_COMM_WORLD);
}

TEST_CASE("a checkpoint of another case is refused with a clear error", "[checkpoint][input]") {
    const int size = world_size();
    const io::CaseSpec c = tiny_moys(0);
    sim::RunOptions opt = quiet_run();
    opt.output = name("ckpt_mismatch", size);
    opt.stop_after = 100;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    const std::vector<io::Override> o{io::parse_override("charge.count=301"),
                                      io::parse_override("run.settle_revolutions=0.01"),
                                      io::parse_override("run.record_revolutions=0.01")};
    const io::CaseSpec other =
        io::load_case(fs::path(MW_SOURCE_DIR) / "cases/moys2001/mill60.toml", o);
    sim::RunOptions r = opt;
    r.stop_after = 0;
    r.resume = sim::checkpoint_path(opt.output);
    CHECK_THROWS_AS(sim::run_case(MPI_COMM_WORLD, other, r), InputError);
}

TEST_CASE("the contact history is written and read in blocks of rows", "[checkpoint]") {
    // a checkpoint written and read two rows at a time (several blocks per rank; on 2 ranks
    // with a different number of blocks each) holds the same history and resumes to the same
    // end, bit for bit, as one written and read in one block
    const int size = world_size();
    const io::CaseSpec c = tiny_moys(0);
    sim::RunOptions opt = quiet_run();
    const auto run_in_blocks = [&](const char* what, std::size_t rows) {
        const std::size_t before = sim::set_checkpoint_block_rows(rows);
        opt.output = name(what, size);
        opt.resume.reset();
        opt.stop_after = 1500;
        sim::run_case(MPI_COMM_WORLD, c, opt);
        opt.stop_after = 0;
        opt.resume = sim::checkpoint_path(opt.output);
        opt.output = name((std::string(what) + "_end").c_str(), size);
        sim::run_case(MPI_COMM_WORLD, c, opt);
        sim::set_checkpoint_block_rows(before);
    };
    run_in_blocks("ckpt_one_block", 1 << 20);
    run_in_blocks("ckpt_blocks", 2);

    const auto a = output::H5File::open_read(MPI_COMM_WORLD,
                                             sim::checkpoint_path(name("ckpt_one_block", size)));
    const auto b =
        output::H5File::open_read(MPI_COMM_WORLD, sim::checkpoint_path(name("ckpt_blocks", size)));
    const auto ids = a.read_int64("/history/ids");
    REQUIRE(ids.size() >= 2 * 5); // three blocks or more
    CHECK(ids == b.read_int64("/history/ids"));
    CHECK(a.read_double("/history/state") == b.read_double("/history/state"));
    CHECK(a.units("/history/state") == b.units("/history/state"));
    CHECK(a.read_double("/particles/position") == b.read_double("/particles/position"));

    const auto x = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_one_block_end", size));
    const auto y = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_blocks_end", size));
    check_same_results(x, y);
    CHECK_THROWS_AS(sim::set_checkpoint_block_rows(0), std::invalid_argument);
}

TEST_CASE("checkpoints of format versions 1 to 7 still resume, their mesh contacts afresh",
          "[checkpoint]") {
    // Version 8 keys a lifter or mesh contact by the smooth surface it is on; versions 1 to 7 by
    // its place among the ball's contacts with that lifter, which names no surface: those
    // entries are not carried over (the contacts start afresh, counted and reported), the rest
    // is. Version 7 keeps 8 initial energies and the quadrature remainder of each ledger row by
    // contact kind; versions 1 to 6 kept 5 energies and, in its place, the tangential springs'
    // work (not read). Version 6 keeps 2 values per contact in /history/ids; versions 1 to 5 also
    // held the contact's count of steps in contact. Version 5 keeps the ball wear per size class at
    // the end of each ledger row; versions 1 to 4 did not (their balls' energies, always written,
    // are summed per class instead). Version 4 stores no mass (computed from the material's density
    // and the radius); versions 1 to 3 held it as /particles/mass. Version 3 stores no inverse
    // inertia (computed from the mass and radius); versions 1 and 2 held it as
    // /particles/inv_inertia. Version 2 keeps 4 values per contact in /history/state; version 1
    // also held the event's abrasion energy and largest normal force. None of these is read: files
    // of versions 7 to 1 made from a version-8 one (those datasets and columns filled with junk)
    // resume to the same end, that of the version-7 file.
    const int rank = world_rank(), size = world_size();
    const io::CaseSpec c = tiny_moys(0);
    sim::RunOptions opt = quiet_run();
    opt.output = name("ckpt_v8", size);
    opt.stop_after = 1500;
    sim::run_case(MPI_COMM_WORLD, c, opt);
    const fs::path v8 = sim::checkpoint_path(opt.output);
    const fs::path v7 = fs::path(name("ckpt_v7", size)).replace_extension(".ckpt.h5");
    const fs::path v6 = fs::path(name("ckpt_v6", size)).replace_extension(".ckpt.h5");
    const fs::path v5 = fs::path(name("ckpt_v5", size)).replace_extension(".ckpt.h5");
    const fs::path v4 = fs::path(name("ckpt_v4", size)).replace_extension(".ckpt.h5");
    const fs::path v3 = fs::path(name("ckpt_v3", size)).replace_extension(".ckpt.h5");
    const fs::path v2 = fs::path(name("ckpt_v2", size)).replace_extension(".ckpt.h5");
    const fs::path v1 = fs::path(name("ckpt_v1", size)).replace_extension(".ckpt.h5");
    std::size_t n_rows = 0;
    hsize_t ledger_dims[2] = {0, 0};
    std::int64_t n_mesh = 0; // history rows of lifter contacts (wall keys from 3 on)
    {
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, v8);
        CHECK(f.attr_int64("/meta", "format_version") == 9);
        CHECK(f.dims("/meta/initial_energy") == std::vector<hsize_t>{8});
        const auto ids = f.read_int64("/history/ids");
        for (std::size_t k = 1; k < ids.size(); k += 2)
            n_mesh += is_wall_partner(ids[k]) && wall_of_partner(ids[k]) >= 3 ? 1 : 0;
        CHECK(f.dims("/history/ids") == std::vector<hsize_t>{f.dims("/history/state").at(0), 2});
        CHECK_FALSE(f.exists("/particles/inv_inertia"));
        CHECK_FALSE(f.exists("/particles/mass"));
        CHECK(f.exists("/particles/e_impact")); // this case books every ball's energy
        const auto d = f.dims("/history/state");
        REQUIRE(d.size() == 2);
        CHECK(d[1] == 4);
        n_rows = static_cast<std::size_t>(d[0]);
        REQUIRE(n_rows > 0);
        const auto l = f.dims("/ledger/rows");
        REQUIRE(l.size() == 2);
        REQUIRE(l[1] > 2);
        ledger_dims[0] = l[0];
        ledger_dims[1] = l[1];
    }
    // the old layouts, with the plain HDF5 API on rank 0 (no REQUIRE there: the other ranks
    // wait at the barrier; the outcome is shared after it)
    const auto set_version = [](hid_t file, std::int64_t v) {
        const hid_t g = H5Gopen2(file, "/meta", H5P_DEFAULT);
        const hid_t a = H5Aopen(g, "format_version", H5P_DEFAULT);
        const herr_t rc = H5Awrite(a, H5T_NATIVE_INT64, &v);
        H5Aclose(a);
        H5Gclose(g);
        return rc >= 0;
    };
    // a dataset of doubles or 64-bit integers made anew in `file` (the old one of that name
    // deleted)
    const auto put = []<class T>(hid_t file, const char* path, int rank_, const hsize_t* dims,
                                 const std::vector<T>& values, bool replace) {
        static_assert(std::is_same_v<T, double> || std::is_same_v<T, std::int64_t>);
        const hid_t type = std::is_same_v<T, double> ? H5T_NATIVE_DOUBLE : H5T_NATIVE_INT64;
        int ok = 1;
        if (replace) ok &= H5Ldelete(file, path, H5P_DEFAULT) >= 0;
        const hid_t space = H5Screate_simple(rank_, dims, nullptr);
        const hid_t d = H5Dcreate2(file, path, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
        ok &= H5Dwrite(d, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) >= 0;
        H5Dclose(d);
        H5Sclose(space);
        return ok;
    };
    REQUIRE(n_mesh > 0); // balls on the lifters at the stop
    int made = 1;
    if (rank == 0) {
        // version 7: the same layout, the mesh keys read as places in a list
        fs::copy_file(v8, v7, fs::copy_options::overwrite_existing);
        hid_t file = H5Fopen(v7.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        made &= set_version(file, 7) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 6: 5 initial energies (kinetic, potential, stored, the booked terms summed,
        // drive work) and in each ledger row one value of junk (the tangential springs' work: not
        // read) in the place of the 7 kinds' quadrature (after impact, abrasion by kind and the
        // drive work)
        fs::copy_file(v7, v6, fs::copy_options::overwrite_existing);
        file = H5Fopen(v6.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        {
            std::vector<double> e(8);
            const hid_t d = H5Dopen2(file, "/meta/initial_energy", H5P_DEFAULT);
            made &= H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, e.data()) >= 0;
            H5Dclose(d);
            const std::vector<double> five{e[0], e[1], e[2], e[4] + e[5] + e[6], e[7]};
            const hsize_t dims[1] = {5};
            made &= put(file, "/meta/initial_energy", 1, dims, five, true);
            constexpr std::size_t kinds = sim::n_contact_kinds, at = 2 * kinds + 1;
            std::vector<double> rows(ledger_dims[0] * ledger_dims[1]);
            const hid_t l = H5Dopen2(file, "/ledger/rows", H5P_DEFAULT);
            made &= H5Dread(l, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()) >= 0;
            H5Dclose(l);
            std::vector<double> cut;
            for (hsize_t r = 0; r < ledger_dims[0]; ++r) {
                const double* row = rows.data() + r * ledger_dims[1];
                cut.insert(cut.end(), row, row + at);
                cut.push_back(-1e30);
                cut.insert(cut.end(), row + at + kinds, row + ledger_dims[1]);
            }
            ledger_dims[1] -= kinds - 1;
            made &= put(file, "/ledger/rows", 2, ledger_dims, cut, true);
        }
        made &= set_version(file, 6) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 5: a third column in /history/ids, of junk (a count of steps: not read)
        fs::copy_file(v6, v5, fs::copy_options::overwrite_existing);
        file = H5Fopen(v5.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        {
            std::vector<std::int64_t> two(2 * n_rows), three(3 * n_rows);
            const hid_t d = H5Dopen2(file, "/history/ids", H5P_DEFAULT);
            made &= H5Dread(d, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, two.data()) >= 0;
            H5Dclose(d);
            for (std::size_t k = 0; k < n_rows; ++k) {
                three[3 * k] = two[2 * k];
                three[3 * k + 1] = two[2 * k + 1];
                three[3 * k + 2] = k % 2 == 0 ? -1 : std::int64_t{1} << 40;
            }
            const hsize_t dims[2] = {n_rows, 3};
            made &= put(file, "/history/ids", 2, dims, three, true);
        }
        made &= set_version(file, 5) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 4: ledger rows without the two class sums of the case's one size class
        fs::copy_file(v5, v4, fs::copy_options::overwrite_existing);
        file = H5Fopen(v4.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        {
            std::vector<double> rows(ledger_dims[0] * ledger_dims[1]);
            const hid_t d = H5Dopen2(file, "/ledger/rows", H5P_DEFAULT);
            made &= H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()) >= 0;
            H5Dclose(d);
            const hsize_t short_dims[2] = {ledger_dims[0], ledger_dims[1] - 2};
            std::vector<double> cut;
            for (hsize_t r = 0; r < ledger_dims[0]; ++r)
                cut.insert(
                    cut.end(), rows.begin() + static_cast<std::ptrdiff_t>(r * ledger_dims[1]),
                    rows.begin() + static_cast<std::ptrdiff_t>(r * ledger_dims[1] + short_dims[1]));
            made &= put(file, "/ledger/rows", 2, short_dims, cut, true);
        }
        made &= set_version(file, 4) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 3: a /particles/mass shaped as /particles/radius, of junk
        fs::copy_file(v4, v3, fs::copy_options::overwrite_existing);
        file = H5Fopen(v3.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        const hid_t radius = H5Dopen2(file, "/particles/radius", H5P_DEFAULT);
        const hid_t rs = H5Dget_space(radius);
        hsize_t mdims[2] = {0, 0};
        const int mrank = H5Sget_simple_extent_dims(rs, mdims, nullptr);
        H5Sclose(rs);
        H5Dclose(radius);
        made &= mrank >= 1 ? 1 : 0;
        const std::vector<double> junk(mrank >= 1 ? mdims[0] : 0, std::nan(""));
        made &= put(file, "/particles/mass", 1, mdims, junk, false);
        made &= set_version(file, 3) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 2: a /particles/inv_inertia shaped as /particles/mass, of junk
        fs::copy_file(v3, v2, fs::copy_options::overwrite_existing);
        file = H5Fopen(v2.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        made &= put(file, "/particles/inv_inertia", 1, mdims, junk, false);
        made &= set_version(file, 2) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
        // version 1: six history columns, the last two of junk
        fs::copy_file(v2, v1, fs::copy_options::overwrite_existing);
        file = H5Fopen(v1.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        std::vector<double> four(4 * n_rows), six(6 * n_rows);
        const hid_t old = H5Dopen2(file, "/history/state", H5P_DEFAULT);
        made &= H5Dread(old, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, four.data()) >= 0;
        H5Dclose(old);
        for (std::size_t k = 0; k < n_rows; ++k) {
            for (std::size_t q = 0; q < 4; ++q) six[6 * k + q] = four[4 * k + q];
            six[6 * k + 4] = -1e30; // junk: must not be read
            six[6 * k + 5] = std::nan("");
        }
        const hsize_t dims[2] = {n_rows, 6};
        made &= put(file, "/history/state", 2, dims, six, true);
        made &= set_version(file, 1) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
    }
    MPI_Bcast(&made, 1, MPI_INT, 0, MPI_COMM_WORLD);
    REQUIRE(made == 1);
    MPI_Barrier(MPI_COMM_WORLD);
    // what a resume keeps of each version's history: all of version 8's, versions 7's and 6's
    // but their lifter contacts
    for (const auto& [file, dropped] :
         {std::pair{v8, std::int64_t{0}}, std::pair{v7, n_mesh}, std::pair{v6, n_mesh}}) {
        INFO(file);
        sim::Scene scene = sim::build_scene(c, sim::scene_part(MPI_COMM_WORLD));
        sim::Engine eng = sim::make_engine(MPI_COMM_WORLD, scene);
        output::H5File scratch =
            output::H5File::create_atomic(MPI_COMM_WORLD, name("ckpt_old_scratch", size));
        sim::RunRecorder rec(c, scene, eng, scratch);
        const sim::CheckpointMeta meta = sim::read_checkpoint(file, eng, rec);
        CHECK(meta.dropped_mesh_contacts == dropped);
        std::int64_t kept = 0, mesh = 0;
        for (const HistoryEntry& h : eng.history()) {
            ++kept;
            mesh += is_wall_partner(h.partner) && wall_of_partner(h.partner) >= 3 ? 1 : 0;
        }
        MPI_Allreduce(MPI_IN_PLACE, &kept, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
        MPI_Allreduce(MPI_IN_PLACE, &mesh, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
        CHECK(kept == static_cast<std::int64_t>(n_rows) - dropped);
        CHECK(mesh == n_mesh - dropped);
    }
    opt.stop_after = 0;
    opt.resume = v7;
    opt.output = name("ckpt_v7_end", size);
    sim::run_case(MPI_COMM_WORLD, c, opt);
    for (const auto& [old, end] : {std::pair{v6, "ckpt_v6_end"}, std::pair{v5, "ckpt_v5_end"},
                                   std::pair{v4, "ckpt_v4_end"}, std::pair{v3, "ckpt_v3_end"},
                                   std::pair{v2, "ckpt_v2_end"}, std::pair{v1, "ckpt_v1_end"}}) {
        opt.resume = old;
        opt.output = name(end, size);
        sim::run_case(MPI_COMM_WORLD, c, opt);
        const auto x = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_v7_end", size));
        const auto y = output::H5File::open_read(MPI_COMM_WORLD, name(end, size));
        check_same_results(x, y, /*balls_close=*/true);
        // the energy balance: the same impact and abrasion; an older file's quadrature counts
        // from the resume
        const auto term = [](const output::H5File& f, const char* a) {
            return f.attr_double("/energy", a);
        };
        CHECK(term(y, "impact_J") == Approx(term(x, "impact_J")).epsilon(1e-12));
        CHECK(term(y, "abrasion_J") == Approx(term(x, "abrasion_J")).epsilon(1e-12));
        CHECK(term(y, "quadrature_J") >= term(x, "quadrature_J")); // both <= 0
    }
    // a version-4 file resumed without the energy per ball: its balls' energies (read and not
    // kept) are the class sums
    {
        sim::RunOptions r = opt;
        r.resume = v4;
        r.output = name("ckpt_v4_noballs_end", size);
        sim::run_case(MPI_COMM_WORLD, tiny_moys(0, false), r);
        const auto x = output::H5File::open_read(MPI_COMM_WORLD, name("ckpt_v7_end", size));
        const auto y = output::H5File::open_read(MPI_COMM_WORLD, r.output);
        CHECK_FALSE(y.exists("/particles/final/impact_energy"));
        CHECK(x.read_double("/particles/final/position") ==
              y.read_double("/particles/final/position"));
        for (const char* path :
             {"/balls/impact_energy_per_ball", "/balls/abrasion_energy_per_ball"}) {
            INFO(path);
            const auto a = x.read_double(path), b = y.read_double(path);
            REQUIRE(a.size() == 1);
            REQUIRE(b.size() == 1);
            CHECK(a[0] > 0);
            CHECK(std::abs(a[0] - b[0]) <= 1e-12 * a[0]);
        }
    }

    // a version this build does not know is refused, naming the file
    made = 1;
    if (rank == 0) {
        const hid_t file = H5Fopen(v1.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
        made = set_version(file, 10) ? 1 : 0;
        made &= H5Fclose(file) >= 0;
    }
    MPI_Bcast(&made, 1, MPI_INT, 0, MPI_COMM_WORLD);
    REQUIRE(made == 1);
    // resuming from `file` throws an InputError that names it and says `phrase`
    const auto refused = [&](const fs::path& file, const char* out, const char* phrase) {
        opt.resume = file;
        opt.output = name(out, size);
        try {
            sim::run_case(MPI_COMM_WORLD, c, opt);
            FAIL(file.string() + " was accepted");
        } catch (const InputError& e) {
            const std::string what = e.what();
            CHECK(what.find(file.string()) != std::string::npos);
            CHECK(what.find(phrase) != std::string::npos);
        }
    };
    refused(v1, "ckpt_v10_end", "format versions 1 to 9");

    // a contact partner that is no particle id (the entries hold ids in 32 bits) is refused on
    // every rank (no hang), naming the file and the dataset
    const fs::path bad = fs::path(name("ckpt_bad_partner", size)).replace_extension(".ckpt.h5");
    if (rank == 0) fs::copy_file(v8, bad, fs::copy_options::overwrite_existing);
    // one row: the ranks that do not own it refuse it too
    REQUIRE(edit_history_ids(
        bad, [](std::vector<std::int64_t>& ids) { ids[1] = std::int64_t{1} << 33; }));
    refused(bad, "ckpt_bad_partner_end", "/history/ids");
}

TEST_CASE("a checkpoint without the energy per ball is refused by a run that books it",
          "[checkpoint][input]") {
    // output.ball_energies off: the checkpoint holds no /particles/e_impact (and the ledger's
    // class sums still resume bit for bit); a run that asks for every ball's energy cannot
    // continue them, and says which key to change, naming the file
    const int size = world_size();
    const io::CaseSpec off = tiny_moys(0, false);
    sim::RunOptions opt = quiet_run();
    opt.output = name("ckpt_noballs", size);
    opt.stop_after = 1500;
    sim::run_case(MPI_COMM_WORLD, off, opt);
    const fs::path ck = sim::checkpoint_path(opt.output);
    {
        const auto f = output::H5File::open_read(MPI_COMM_WORLD, ck);
        CHECK_FALSE(f.exists("/particles/e_impact"));
        CHECK_FALSE(f.exists("/particles/e_abrasion"));
    }
    opt.stop_after = 0;
    opt.resume = ck;
    opt.output = name("ckpt_noballs_on_end", size);
    try {
        sim::run_case(MPI_COMM_WORLD, tiny_moys(0, true), opt);
        FAIL("a checkpoint without energies per ball was resumed with output.ball_energies");
    } catch (const InputError& e) {
        const std::string what = e.what();
        CHECK(what.find(ck.string()) != std::string::npos);
        CHECK(what.find("output.ball_energies") != std::string::npos);
    }
    // resumed as it was written: the same end as the run in one go
    opt.output = name("ckpt_noballs_end", size);
    sim::run_case(MPI_COMM_WORLD, off, opt);
    sim::RunOptions whole = quiet_run();
    whole.output = name("ckpt_noballs_whole", size);
    sim::run_case(MPI_COMM_WORLD, off, whole);
    const auto x = output::H5File::open_read(MPI_COMM_WORLD, opt.output);
    const auto y = output::H5File::open_read(MPI_COMM_WORLD, whole.output);
    for (const char* path : {"/particles/final/position", "/balls/impact_energy_per_ball",
                             "/balls/abrasion_energy_per_ball", "/cells/impact_energy"}) {
        INFO(path);
        CHECK(x.read_double(path) == y.read_double(path));
    }
}

namespace {

/// The records of a checkpoint read into an engine and recorder of case `c` on `comm` (the
/// set-up of sim::run_case, then sim::read_checkpoint).
struct Restored {
    sim::Ledger ledger;
    std::vector<Real> local;
};
Restored restore_records(MPI_Comm comm, const io::CaseSpec& c, const fs::path& ckpt,
                         const std::string& scratch) {
    sim::Scene scene = sim::build_scene(c, sim::scene_part(comm));
    sim::Engine eng = sim::make_engine(comm, scene);
    output::H5File file = output::H5File::create_atomic(comm, scratch);
    sim::RunRecorder rec(c, scene, eng, file);
    (void)sim::read_checkpoint(ckpt, eng, rec);
    return {eng.ledger(), rec.state().local};
}

/// Row `r` of a checkpoint's /ledger/rows unpacked into a ledger shaped like `shape`.
sim::Ledger ledger_row(const output::H5File& f, const sim::Ledger& shape, int r) {
    sim::Ledger L = shape;
    std::vector<Real> row;
    f.read_row_range("/ledger/rows", static_cast<hsize_t>(r), 1, shape.packed_size(), row);
    REQUIRE(L.unpack(row));
    return L;
}

} // namespace

TEST_CASE("a checkpoint resumed on another number of ranks carries its booked records",
          "[checkpoint][mpi]") {
    // On another rank count rank 0 takes the sum of the old ranks' additive records (energies,
    // facet energies, lifter forces, spectra, position density) and every rank keeps the ones
    // all ranks hold alike (window length, steps, lifter bin samples); the other ranks' additive
    // records are zero. The rows are read one at a time (the peak of a 2-rank resume of a 1-rank
    // Lethabo checkpoint, docs/performance.md §5).
    const int rank = world_rank(), size = world_size();
    const io::CaseSpec c = tiny_moys(0);
    sim::RunOptions opt = quiet_run();
    opt.stop_after = 2500; // inside the recording window (it begins near step 1,600)
    MPI_Comm self = MPI_COMM_NULL;
    MPI_Comm_split(MPI_COMM_WORLD, rank == 0 ? 0 : MPI_UNDEFINED, 0, &self);

    // the sums expected of a checkpoint written on `old_ranks` ranks, from its rows one by one
    const auto check_sums = [&](const fs::path& ckpt, int old_ranks, const Restored& got,
                                MPI_Comm comm) {
        const auto f = output::H5File::open_read(comm, ckpt);
        REQUIRE(f.attr_int64("/meta", "ranks") == old_ranks);
        const sim::Ledger first = ledger_row(f, got.ledger, 0);
        REQUIRE(first.rec_time > 0); // the window had begun: the records are not all zero
        std::vector<Real> local(got.local.size(), 0.0), row;
        sim::Ledger sum = first;
        for (int r = 0; r < old_ranks; ++r) {
            f.read_row_range("/recorder/local", static_cast<hsize_t>(r), 1, local.size(), row);
            for (std::size_t k = 0; k < local.size(); ++k) local[k] += row[k];
            if (r == 0) continue;
            const sim::Ledger L = ledger_row(f, got.ledger, r);
            for (std::size_t k = 0; k < sum.facet_impact.size(); ++k) {
                sum.facet_impact[k] += L.facet_impact[k];
                sum.facet_abrasion[k] += L.facet_abrasion[k];
            }
            for (std::size_t k = 0; k < sum.lifter_fn_sum.size(); ++k) {
                sum.lifter_fn_sum[k] += L.lifter_fn_sum[k];
                sum.lifter_contacts[k] += L.lifter_contacts[k];
            }
            for (int q = 0; q < sim::n_contact_kinds; ++q) {
                sum.impact[static_cast<std::size_t>(q)] += L.impact[static_cast<std::size_t>(q)];
                sum.rec_abrasion[static_cast<std::size_t>(q)] +=
                    L.rec_abrasion[static_cast<std::size_t>(q)];
            }
            sum.drive_work += L.drive_work;
            sum.events_ball_ball += L.events_ball_ball;
            for (std::size_t k = 0; k < sum.spectrum_ball_wall.counts.size(); ++k)
                sum.spectrum_ball_wall.counts[k] += L.spectrum_ball_wall.counts[k];
        }
        return std::pair{sum, local};
    };
    const auto near = [](Real a, Real b) { return std::abs(a - b) <= 1e-12 * std::abs(b); };

    if (size == 2) { // 2 -> 1: rank 0 alone takes the sums of both rows
        opt.output = name("ckpt_records_2to1", size);
        sim::run_case(MPI_COMM_WORLD, c, opt);
        if (rank == 0) {
            const fs::path ckpt = sim::checkpoint_path(opt.output);
            const Restored got =
                restore_records(self, c, ckpt, name("ckpt_records_scratch1", size));
            const auto [sum, local] = check_sums(ckpt, 2, got, self);
            const sim::Ledger& L = got.ledger;
            CHECK(L.rec_time == sum.rec_time);
            CHECK(L.rec_steps == sum.rec_steps);
            CHECK(L.lifter_samples == sum.lifter_samples);
            CHECK(L.events_ball_ball == sum.events_ball_ball);
            CHECK(L.lifter_contacts == sum.lifter_contacts);
            CHECK(L.spectrum_ball_wall.counts == sum.spectrum_ball_wall.counts);
            CHECK(near(L.drive_work, sum.drive_work));
            for (int q = 0; q < sim::n_contact_kinds; ++q) {
                CHECK(near(L.impact[static_cast<std::size_t>(q)],
                           sum.impact[static_cast<std::size_t>(q)]));
                CHECK(near(L.rec_abrasion[static_cast<std::size_t>(q)],
                           sum.rec_abrasion[static_cast<std::size_t>(q)]));
            }
            std::size_t differ = 0;
            for (std::size_t k = 0; k < L.facet_impact.size(); ++k)
                differ += near(L.facet_impact[k], sum.facet_impact[k]) &&
                                  near(L.facet_abrasion[k], sum.facet_abrasion[k])
                              ? 0
                              : 1;
            for (std::size_t k = 0; k < L.lifter_fn_sum.size(); ++k)
                differ += near(L.lifter_fn_sum[k], sum.lifter_fn_sum[k]) ? 0 : 1;
            for (std::size_t k = 0; k < local.size(); ++k)
                differ += near(got.local[k], local[k]) ? 0 : 1;
            CHECK(differ == 0);
        }
        MPI_Barrier(MPI_COMM_WORLD);
    }

    // 1 -> size: written on rank 0 alone; rank 0 takes its records, the others keep only the
    // records every rank holds alike
    opt.output = name("ckpt_records_1to", size);
    if (rank == 0) sim::run_case(self, c, opt);
    MPI_Barrier(MPI_COMM_WORLD);
    const fs::path ckpt = sim::checkpoint_path(name("ckpt_records_1to", size));
    const Restored got =
        restore_records(MPI_COMM_WORLD, c, ckpt, name("ckpt_records_scratch2", size));
    const auto [row0, local0] = check_sums(ckpt, 1, got, MPI_COMM_WORLD);
    const sim::Ledger& L = got.ledger;
    CHECK(L.rec_time == row0.rec_time);
    CHECK(L.rec_steps == row0.rec_steps);
    CHECK(L.lifter_samples == row0.lifter_samples);
    // the packed row in blocks (a checkpoint writes it so) is the whole packed row
    {
        const std::vector<Real> whole = L.pack();
        REQUIRE(whole.size() == L.packed_size());
        std::vector<Real> parts(whole.size(), -1.0);
        for (std::size_t first = 0; first < parts.size(); first += 7)
            L.pack_range(first, std::span<Real>(parts).subspan(
                                    first, std::min<std::size_t>(7, parts.size() - first)));
        CHECK(parts == whole);
        // and unpacked in blocks (a resume reads it so) into a zeroed copy, it is the ledger
        sim::Ledger back = L;
        back.clear_additive();
        for (std::size_t first = 0; first < whole.size(); first += 5)
            CHECK(back.unpack_range(first,
                                    std::span<const Real>(whole).subspan(
                                        first, std::min<std::size_t>(5, whole.size() - first))));
        CHECK(back.pack() == whole);
        CHECK_FALSE(back.unpack_range(whole.size() - 1, std::span<const Real>(whole).first(2)));
        CHECK(L.ball_impact.size() == 1); // the case's one size class, at the row's end
        CHECK(whole[whole.size() - 2] == L.ball_impact[0]);
        CHECK(whole.back() == L.ball_abrasion[0]);
    }
    if (rank == 0) {
        CHECK(L.pack() == row0.pack());
        CHECK(L.ball_impact[0] > 0);
        CHECK(got.local == local0);
    } else {
        const auto zero = [](const auto& v) {
            return std::all_of(v.begin(), v.end(), [](auto x) { return x == 0; });
        };
        CHECK(zero(L.impact));
        CHECK(zero(L.rec_abrasion));
        CHECK(L.drive_work == 0);
        CHECK(L.events_ball_ball == 0);
        CHECK(zero(L.facet_impact));
        CHECK(zero(L.lifter_fn_sum));
        CHECK(zero(L.lifter_contacts));
        CHECK(zero(L.spectrum_ball_wall.counts));
        CHECK(zero(got.local));
        CHECK(std::any_of(row0.facet_impact.begin(), row0.facet_impact.end(),
                          [](Real x) { return x > 0; })); // there was something to zero
    }
    if (self != MPI_COMM_NULL) MPI_Comm_free(&self);
}
