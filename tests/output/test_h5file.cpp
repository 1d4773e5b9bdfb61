// H5File: the same distributed data written from 1, 2 and 4 ranks gives the same file content,
// checked bitwise against an independently computed expectation read back with the plain
// (serial) HDF5 API; atomic replace; readers; argument checks.
#include "millwear/core/error.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/output/particles.hpp"

#include <catch2/catch.hpp>
#include <hdf5.h>
#include <mpi.h>

#include "mpi_world.hpp"
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <span>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using mw::GlobalId;
using mw::output::H5File;

namespace {

using mw::test::world_rank;
using mw::test::world_size;
/// A file name unique per test and rank count (ctest may run np1/np2/np4 at once).
fs::path name(const std::string& stem) {
    return fs::path(stem + "-np" + std::to_string(world_size()) + ".h5");
}

/// Value of component c of the row of particle `id` (not exactly representable on purpose).
double value(GlobalId id, int c) {
    return std::sin(0.37 * static_cast<double>(id) + c) * 1e3;
}

/// The ids this rank holds: a scattered assignment, in a scrambled local order.
std::vector<GlobalId> my_ids(std::int64_t n) {
    std::vector<GlobalId> ids;
    for (GlobalId k = n - 1; k >= 0; --k)
        if ((k * 7919 + 13) % world_size() == world_rank()) ids.push_back(k);
    return ids;
}

/// The rows of `ids`, value(id, c) for c < 3, in the order of the ids.
std::vector<double> rows_of(const std::vector<GlobalId>& ids) {
    std::vector<double> rows;
    for (GlobalId id : ids)
        for (int c = 0; c < 3; ++c) rows.push_back(value(id, c));
    return rows;
}

/// Reads a whole double dataset with the serial HDF5 API (no mpio, none of H5File's code).
std::vector<double> serial_read(const fs::path& file, const char* path,
                                std::vector<hsize_t>& dims) {
    const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const hid_t d = H5Dopen2(f, path, H5P_DEFAULT);
    REQUIRE(d >= 0);
    const hid_t s = H5Dget_space(d);
    dims.assign(static_cast<std::size_t>(H5Sget_simple_extent_ndims(s)), 0);
    H5Sget_simple_extent_dims(s, dims.data(), nullptr);
    hsize_t n = 1;
    for (hsize_t x : dims) n *= x;
    std::vector<double> out(n);
    if (n > 0)
        REQUIRE(H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) >= 0);
    H5Sclose(s);
    H5Dclose(d);
    H5Fclose(f);
    return out;
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

} // namespace

TEST_CASE("write_by_id gives the same file content on any number of ranks", "[output][mpi]") {
    // not a multiple of 2 or 4: uneven id blocks; more than two of the 32,768-row blocks that
    // one rank writes at a time
    const std::int64_t n = 70003;
    const fs::path file = name("same_content");
    const auto ids = my_ids(n);
    std::vector<double> pos, rad;
    std::vector<std::int64_t> id_rows;
    for (GlobalId id : ids) {
        for (int c = 0; c < 3; ++c) pos.push_back(value(id, c));
        rad.push_back(value(id, 7));
        id_rows.push_back(id * 3 + 1);
    }
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        f.write_by_id("/particles/final/position", ids, pos, 3, n, "m");
        f.write_by_id("/particles/final/radius", ids, rad, 1, n, "m");
        f.write_by_id("/particles/final/tag", ids, id_rows, 1, n);
        // the same rows by 32-bit ids (a particle store's, mw::StoreId)
        const std::vector<mw::StoreId> narrow(ids.begin(), ids.end());
        f.write_by_id("/particles/final/position_by_narrow_ids", narrow, pos, 3, n, "m");
        // 32- and 16-bit integer rows (a store's ids and material indices), written as 64-bit
        std::vector<std::int32_t> tag32;
        std::vector<std::uint16_t> tag16;
        for (GlobalId id : ids) {
            tag32.push_back(static_cast<std::int32_t>(id * 3 + 1));
            tag16.push_back(static_cast<std::uint16_t>(id % 65536));
        }
        f.write_by_id("/particles/final/tag32", narrow, tag32, 1, n);
        f.write_by_id("/particles/final/tag16", ids, tag16, 1, n);
        const std::vector<double> edges{0.5, 1.5, 2.5};
        f.write("/spectra/edges", edges, {3}, "J");
        auto traj = f.series("/particles/trajectory/position", 3, n, "m");
        for (int t = 0; t < 3; ++t) {
            std::vector<double> rows;
            for (GlobalId id : ids)
                for (int c = 0; c < 3; ++c) rows.push_back(value(id, c) + t);
            traj.append(ids, rows, 0.25 * t);
        }
        CHECK(traj.frames() == 3);
        f.attr("/summary", "power_W", 12.5, "W");
        f.attr("/summary", "ranks", std::int64_t{world_size()});
        f.attr("/summary", "case", std::string("lab mill"));
        f.commit();
    }
    REQUIRE(fs::exists(file));
    CHECK_FALSE(fs::exists(fs::path(file.string() + ".tmp")));

    if (world_rank() == 0) {
        std::vector<double> expect_pos, expect_rad, expect_traj;
        for (GlobalId id = 0; id < n; ++id) {
            for (int c = 0; c < 3; ++c) expect_pos.push_back(value(id, c));
            expect_rad.push_back(value(id, 7));
        }
        for (int t = 0; t < 3; ++t)
            for (GlobalId id = 0; id < n; ++id)
                for (int c = 0; c < 3; ++c) expect_traj.push_back(value(id, c) + t);
        std::vector<hsize_t> dims;
        CHECK(bitwise_equal(serial_read(file, "/particles/final/position", dims), expect_pos));
        CHECK(dims == std::vector<hsize_t>{70003, 3});
        CHECK(bitwise_equal(serial_read(file, "/particles/final/position_by_narrow_ids", dims),
                            expect_pos));
        CHECK(dims == std::vector<hsize_t>{70003, 3});
        CHECK(bitwise_equal(serial_read(file, "/particles/final/radius", dims), expect_rad));
        CHECK(dims == std::vector<hsize_t>{70003});
        CHECK(
            bitwise_equal(serial_read(file, "/particles/trajectory/position", dims), expect_traj));
        CHECK(dims == std::vector<hsize_t>{3, 70003, 3});
        CHECK(serial_read(file, "/particles/trajectory/time", dims) ==
              std::vector<double>{0.0, 0.25, 0.5});
        CHECK(serial_read(file, "/spectra/edges", dims) == std::vector<double>{0.5, 1.5, 2.5});
    }

    // Readers, collective, on every rank.
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    CHECK(r.units("/particles/final/position") == "m");
    CHECK(r.units("/particles/trajectory/time") == "s");
    CHECK(r.units("/particles/final/tag").empty());
    CHECK(r.attr_double("/summary", "power_W") == 12.5);
    CHECK(r.attr_string("/summary", "power_W_units") == "W");
    CHECK(r.attr_int64("/summary", "ranks") == world_size());
    CHECK(r.attr_string("/summary", "case") == "lab mill");
    CHECK(r.exists("/particles/final/radius"));
    CHECK_FALSE(r.exists("/nothing/here"));
    CHECK(r.dims("/particles/trajectory/position") == std::vector<hsize_t>{3, 70003, 3});
    const auto tags = r.read_int64("/particles/final/tag");
    REQUIRE(tags.size() == 70003);
    for (std::int64_t k = 0; k < n; ++k) REQUIRE(tags[static_cast<std::size_t>(k)] == 3 * k + 1);
    CHECK(r.read_int64("/particles/final/tag32") == tags);
    const auto tags16 = r.read_int64("/particles/final/tag16");
    REQUIRE(tags16.size() == 70003);
    bool same16 = true;
    for (std::int64_t k = 0; k < n; ++k)
        same16 = same16 && tags16[static_cast<std::size_t>(k)] == k % 65536;
    CHECK(same16);
    CHECK(r.dims("/particles/final/tag32") == std::vector<hsize_t>{70003});

    // read_by_id: each rank asks for another scattered set (with a repeat).
    std::vector<GlobalId> want;
    for (GlobalId k = world_rank(); k < n; k += 5) want.push_back(n - 1 - k);
    want.push_back(0);
    const auto got = r.read_by_id("/particles/final/position", want);
    REQUIRE(got.size() == want.size() * 3);
    bool all = true;
    for (std::size_t i = 0; i < want.size(); ++i)
        for (int c = 0; c < 3; ++c)
            all = all && got[3 * i + static_cast<std::size_t>(c)] == value(want[i], c);
    CHECK(all);
    const auto got_tag = r.read_int64_by_id("/particles/final/tag", want);
    REQUIRE(got_tag.size() == want.size());
    CHECK(got_tag.back() == 1);
    CHECK(got_tag.front() == 3 * want.front() + 1);
    CHECK_THROWS_AS(r.read_by_id("/particles/final/radius", std::vector<GlobalId>{n}),
                    mw::InputError);
    CHECK_THROWS_AS(r.dims("/missing"), mw::InputError);
    CHECK_THROWS_AS(r.attr_double("/summary", "missing"), mw::InputError);
}

TEST_CASE("a file that is not committed leaves the previous result untouched", "[output][mpi]") {
    const fs::path file = name("uncommitted");
    const std::vector<double> one{1.0}, two{2.0};
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        f.write("/x", one, {1}, "m");
        f.commit();
    }
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        f.write("/x", two, {1}, "m");
        // while it is being written, the final path still holds the old content
        if (world_rank() == 0) {
            std::vector<hsize_t> d;
            CHECK(serial_read(file, "/x", d) == one);
            CHECK(fs::exists(fs::path(file.string() + ".tmp")));
        }
        MPI_Barrier(MPI_COMM_WORLD);
    } // destroyed without commit
    CHECK_FALSE(fs::exists(fs::path(file.string() + ".tmp")));
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    CHECK(r.read_double("/x") == one);
}

TEST_CASE("open_read names the file when it is missing or not HDF5", "[output][mpi]") {
    const fs::path missing = name("does-not-exist");
    try {
        H5File::open_read(MPI_COMM_WORLD, missing);
        FAIL("no exception");
    } catch (const mw::InputError& e) {
        CHECK(e.file() == missing.string());
        CHECK(std::string(e.what()).find("not found") != std::string::npos);
    }
    const fs::path text = name("not-hdf5");
    if (world_rank() == 0) std::ofstream(text) << "this is not HDF5\n";
    MPI_Barrier(MPI_COMM_WORLD);
    try {
        H5File::open_read(MPI_COMM_WORLD, text);
        FAIL("no exception");
    } catch (const mw::InputError& e) {
        CHECK(e.file() == text.string());
        CHECK(std::string(e.what()).find("not an HDF5 file") != std::string::npos);
    }
    CHECK_THROWS_AS(H5File::create_atomic(MPI_COMM_WORLD, "no/such/dir/out.h5"), mw::InputError);
}

TEST_CASE("write_by_id refuses ids that are not a permutation", "[output][mpi]") {
    H5File f = H5File::create_atomic(MPI_COMM_WORLD, name("bad_ids"));
    const std::int64_t n = 2 * world_size();
    // every rank gives ids 0 and 1: duplicates (and ids >= 2 missing) as soon as size > 1
    const std::vector<GlobalId> dup{0, 1};
    const std::vector<double> rows{1.0, 2.0};
    if (world_size() > 1)
        CHECK_THROWS_AS(f.write_by_id("/a", dup, rows, 1, n, ""), std::invalid_argument);
    else // one rank writes in blocks through its own id map: a duplicate there too
        CHECK_THROWS_AS(f.write_by_id("/a", std::vector<GlobalId>{1, 1}, rows, 1, n, ""),
                        std::invalid_argument);
    // an id out of range
    std::vector<GlobalId> ids{2 * world_rank(), 2 * world_rank() + 1};
    if (world_rank() == 0) ids[1] = n;
    CHECK_THROWS_AS(f.write_by_id("/b", ids, rows, 1, n, ""), std::invalid_argument);
    // row count not matching ncomp
    CHECK_THROWS_AS(f.write_by_id("/c",
                                  std::vector<GlobalId>{2 * world_rank(), 2 * world_rank() + 1},
                                  rows, 2, n, ""),
                    std::invalid_argument);
    // shape of a replicated write
    CHECK_THROWS_AS(f.write("/d", rows, {3}, "m"), std::invalid_argument);
    // the right call works after the failures
    f.write_by_id("/e", std::vector<GlobalId>{2 * world_rank(), 2 * world_rank() + 1}, rows, 1, n,
                  "");
    f.commit();
    H5File r = H5File::open_read(MPI_COMM_WORLD, name("bad_ids"));
    const auto e = r.read_double("/e");
    REQUIRE(e.size() == static_cast<std::size_t>(n));
    CHECK(e[0] == 1.0);
    CHECK(e[static_cast<std::size_t>(n - 1)] == 2.0);
    CHECK_FALSE(r.exists("/a"));
}

TEST_CASE("fewer rows than ranks, and empty datasets", "[output][mpi]") {
    const fs::path file = name("tiny");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        // 3 rows: on 4 ranks one rank holds none and one id block is empty
        std::vector<GlobalId> ids;
        std::vector<double> rows;
        for (GlobalId k = 0; k < 3; ++k)
            if (k % world_size() == (world_rank() + 1) % world_size()) {
                ids.push_back(k);
                rows.insert(rows.end(), {value(k, 0), value(k, 1)});
            }
        f.write_by_id("/small", ids, rows, 2, 3, "m");
        auto s = f.series("/frames/x", 2, 3, "m");
        s.append(ids, rows, 1.0);
        s.append(ids, rows, 2.0);
        const std::vector<GlobalId> none;
        const std::vector<double> nothing;
        f.write_by_id("/empty", none, nothing, 3, 0, "m");
        f.write("/empty_replicated", nothing, {0}, "J");
        f.commit();
    }
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    const auto small = r.read_double("/small");
    REQUIRE(small.size() == 6);
    for (GlobalId k = 0; k < 3; ++k) {
        CHECK(small[static_cast<std::size_t>(2 * k)] == value(k, 0));
        CHECK(small[static_cast<std::size_t>(2 * k + 1)] == value(k, 1));
    }
    CHECK(r.dims("/frames/x") == std::vector<hsize_t>{2, 3, 2});
    CHECK(r.read_double("/frames/time") == std::vector<double>{1.0, 2.0});
    CHECK(r.read_double("/frames/x") == [&] {
        std::vector<double> v;
        for (int t = 0; t < 2; ++t) v.insert(v.end(), small.begin(), small.end());
        return v;
    }());
    CHECK(r.dims("/empty") == std::vector<hsize_t>{0, 3});
    CHECK(r.read_double("/empty").empty());
    CHECK(r.read_double("/empty_replicated").empty());
    // a rank asking for nothing while the others ask
    std::vector<GlobalId> want;
    if (world_rank() == 0) want = {2, 0};
    const auto got = r.read_by_id("/small", want);
    CHECK(got.size() == want.size() * 2);
    if (world_rank() == 0) CHECK(got[0] == value(2, 0));
}

TEST_CASE("write_final_state from a particle store skips the ghosts", "[output][mpi]") {
    const std::int64_t n = 40;
    mw::ParticleStore s;
    for (GlobalId k = world_rank(); k < n; k += world_size())
        mw::push_particle(s, k, 0, 0.01 + 1e-4 * static_cast<double>(k),
                          mw::Vec3(value(k, 0), value(k, 1), value(k, 2)), mw::Vec3(1, 2, 3),
                          mw::Vec3(-1, -2, -3));
    s.n_owned = s.size();
    mw::push_particle(s, 0, 0, 9.0, mw::Vec3(9, 9, 9), mw::Vec3(9, 9, 9),
                      mw::Vec3(9, 9, 9)); // a ghost copy of particle 0
    const fs::path file = name("final_state");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        mw::output::write_final_state(f, mw::output::owned_rows(s, n), 2.5);
        mw::output::TrajectoryWriter traj(f, n);
        traj.append(mw::output::owned_rows(s, n), 0.5);
        f.commit();
    }
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    const auto pos = r.read_double("/particles/final/position");
    const auto rad = r.read_double("/particles/final/radius");
    const auto id = r.read_int64("/particles/final/id");
    const auto w = r.read_double("/particles/final/angular_velocity");
    REQUIRE(pos.size() == 3 * n);
    bool ok = true;
    for (GlobalId k = 0; k < n; ++k) {
        const auto i = static_cast<std::size_t>(k);
        ok = ok && pos[3 * i] == value(k, 0) && pos[3 * i + 2] == value(k, 2) && id[i] == k &&
             rad[i] == 0.01 + 1e-4 * static_cast<double>(k) && w[3 * i + 1] == -2.0;
    }
    CHECK(ok);
    CHECK(r.units("/particles/final/angular_velocity") == "rad/s");
    CHECK(r.attr_double("/particles/final", "time") == 2.5);
    CHECK(r.dims("/particles/trajectory/velocity") == std::vector<hsize_t>{1, 40, 3});
    CHECK(r.read_double("/particles/trajectory/time") == std::vector<double>{0.5});
}

TEST_CASE("write_concat joins the rows of the ranks in rank order", "[output][mpi]") {
    const fs::path file = name("concat");
    // rank r holds r + 1 rows of (r, k) pairs, rank 1 none when there are several ranks
    std::vector<std::int64_t> rows;
    const int mine = (world_size() > 1 && world_rank() == 1) ? 0 : world_rank() + 1;
    for (int k = 0; k < mine; ++k) rows.insert(rows.end(), {world_rank(), k});
    std::vector<double> one(static_cast<std::size_t>(mine), 0.5 * world_rank());
    std::int64_t expect_total = 0;
    for (int r = 0; r < world_size(); ++r) expect_total += (world_size() > 1 && r == 1) ? 0 : r + 1;
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        CHECK(f.write_concat("/history/pairs", rows, 2) == expect_total);
        CHECK(f.write_concat("/history/value", one, 1, "J") == expect_total);
        // the same one-value rows a block of 2 at a time: the same 1-D dataset
        f.write_concat_blocks(
            "/history/value_blocks", one.size(), 1, 2,
            [&](std::size_t first, std::span<double> out) {
                std::copy_n(one.begin() + static_cast<std::ptrdiff_t>(first), out.size(),
                            out.begin());
            },
            "J");
        CHECK_THROWS_AS(f.write_concat("/bad", std::vector<double>{1.0}, 2, ""),
                        std::invalid_argument);
        f.commit();
    }
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    CHECK(r.dims("/history/pairs") == std::vector<hsize_t>{static_cast<hsize_t>(expect_total), 2});
    const auto all = r.read_int64("/history/pairs");
    std::vector<std::int64_t> expect;
    for (int q = 0; q < world_size(); ++q) {
        const int n = (world_size() > 1 && q == 1) ? 0 : q + 1;
        for (int k = 0; k < n; ++k) expect.insert(expect.end(), {q, k});
    }
    CHECK(all == expect);
    CHECK(r.units("/history/value") == "J");
    CHECK(r.dims("/history/value_blocks") ==
          std::vector<hsize_t>{static_cast<hsize_t>(expect_total)});
    CHECK(r.read_double("/history/value_blocks") == r.read_double("/history/value"));
}

TEST_CASE("write_rank_row_blocks writes one row per rank, a block of values at a time",
          "[output][mpi]") {
    // 11 values a rank in blocks of 4 (the last one short); row r holds rank r's values
    const fs::path file = name("rank_rows");
    const std::size_t len = 11;
    const auto v = [](int r, std::size_t k) { return value(r, static_cast<int>(k)); };
    std::vector<std::size_t> firsts;
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        f.write_rank_row_blocks(
            "/ledger/rows", len, 4,
            [&](std::size_t first, std::span<double> out) {
                firsts.push_back(first);
                for (std::size_t k = 0; k < out.size(); ++k) out[k] = v(world_rank(), first + k);
            },
            "J");
        // rows of unequal length are refused on every rank
        if (world_size() > 1)
            CHECK_THROWS_AS(f.write_rank_row_blocks(
                                "/bad", len + static_cast<std::size_t>(world_rank() == 0 ? 1 : 0),
                                4, [](std::size_t, std::span<double>) {}, ""),
                            std::invalid_argument);
        CHECK_THROWS_AS(f.write_rank_row_blocks(
                            "/bad", len, 0, [](std::size_t, std::span<double>) {}, ""),
                        std::invalid_argument);
        f.commit();
    }
    CHECK(firsts == std::vector<std::size_t>{0, 4, 8});
    if (world_rank() == 0) {
        std::vector<hsize_t> dims;
        const auto all = serial_read(file, "/ledger/rows", dims);
        CHECK(dims == std::vector<hsize_t>{static_cast<hsize_t>(world_size()), len});
        std::vector<double> expect;
        for (int r = 0; r < world_size(); ++r)
            for (std::size_t k = 0; k < len; ++k) expect.push_back(v(r, k));
        CHECK(bitwise_equal(all, expect));
    }
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    std::vector<double> row;
    r.read_row_range("/ledger/rows", static_cast<hsize_t>(world_rank()), 1, len, row);
    REQUIRE(row.size() == len);
    for (std::size_t k = 0; k < len; ++k) CHECK(row[k] == v(world_rank(), k));
    CHECK(r.units("/ledger/rows") == "J");
    // read back in blocks of 3, each rank another rank's row (the last rank reads row 0)
    const int other = (world_rank() + 1) % world_size();
    std::vector<std::size_t> got_firsts;
    std::vector<double> got;
    r.read_row_blocks("/ledger/rows", static_cast<hsize_t>(other), 3,
                      [&](std::size_t first, std::span<const double> vals) {
                          got_firsts.push_back(first);
                          CHECK(vals.size() == std::min<std::size_t>(3, len - first));
                          got.insert(got.end(), vals.begin(), vals.end());
                      });
    CHECK(got_firsts == std::vector<std::size_t>{0, 3, 6, 9});
    REQUIRE(got.size() == len);
    for (std::size_t k = 0; k < len; ++k) CHECK(got[k] == v(other, k));
    // a row past the end, and a block of 0, are refused naming the dataset
    CHECK_THROWS_AS(r.read_row_blocks("/ledger/rows", static_cast<hsize_t>(world_size()), 3,
                                      [](std::size_t, std::span<const double>) {}),
                    mw::InputError);
    CHECK_THROWS_AS(
        r.read_row_blocks("/ledger/rows", 0, 0, [](std::size_t, std::span<const double>) {}),
        mw::InputError);
}

TEST_CASE("a copied unfinished file seeds a new one that continues and trims its series",
          "[output][mpi][resume]") {
    const std::int64_t n = 23;
    const auto ids = my_ids(n);
    auto rows = [&](double t) {
        std::vector<double> r;
        for (GlobalId id : ids)
            for (int c = 0; c < 3; ++c) r.push_back(value(id, c) + t);
        return r;
    };
    const fs::path first = name("seed-first"), frames = name("seed-frames"),
                   second = name("seed-second");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, first);
        auto s = f.series("/traj/x", 3, n, "m");
        for (double t : {0.0, 1.0, 2.0}) s.append(ids, rows(t), t);
        f.flush(); // the tmp is a consistent HDF5 file from here
        H5File::copy_atomic(MPI_COMM_WORLD, f.open_path(), frames);
        // the writer goes on; the copy keeps the three frames
        s.append(ids, rows(3.0), 3.0);
    } // not committed: the tmp goes, the copy stays
    REQUIRE(fs::exists(frames));
    CHECK_FALSE(fs::exists(fs::path(first.string() + ".tmp")));
    {
        H5File f = H5File::create_atomic_from(MPI_COMM_WORLD, second, frames);
        auto s = f.series("/traj/x", 3, n, "m");
        CHECK(s.frames() == 3);
        s.truncate(2); // the checkpoint counted two frames
        CHECK(s.frames() == 2);
        CHECK_THROWS_AS(s.truncate(5), std::invalid_argument);
        s.append(ids, rows(7.0), 7.0);
        f.commit();
    }
    std::vector<hsize_t> dims;
    const auto t = serial_read(second, "/traj/time", dims);
    CHECK(t == std::vector<double>{0.0, 1.0, 7.0});
    const auto x = serial_read(second, "/traj/x", dims);
    CHECK(dims == std::vector<hsize_t>{3, static_cast<hsize_t>(n), 3});
    for (GlobalId id = 0; id < n; ++id)
        for (int c = 0; c < 3; ++c) {
            const auto k = static_cast<std::size_t>(id * 3 + c);
            CHECK(x[k] == value(id, c));
            CHECK(x[2 * static_cast<std::size_t>(n) * 3 + k] == value(id, c) + 7.0);
        }
    CHECK_THROWS_AS(
        H5File::create_atomic_from(MPI_COMM_WORLD, name("seed-third"), name("no-such-seed")),
        mw::InputError);
}

TEST_CASE("a released file opens again at its next use and loses nothing", "[output][mpi]") {
    const std::int64_t n = 9001; // several write rounds on every rank count
    const auto ids = my_ids(n);
    const std::vector<double> pos = rows_of(ids);
    const fs::path file = name("released");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        auto traj = f.series("/traj/x", 3, n, "m");
        f.release();
        CHECK(f.released());
        f.release(); // a second release is nothing
        f.flush();   // nothing to flush: closed files are on disk
        // a copy of a released file is a complete HDF5 file
        const fs::path copy = name("released-copy");
        H5File::copy_atomic(MPI_COMM_WORLD, f.open_path(), copy);
        {
            H5File c = H5File::open_read(MPI_COMM_WORLD, copy);
            CHECK(c.exists("/traj/x"));
        }
        traj.append(ids, pos, 0.0); // opens the file again
        CHECK_FALSE(f.released());
        f.release();
        f.write_by_id("/final/position", ids, pos, 3, n, "m");
        f.release();
        traj.append(ids, pos, 1.0);
        f.attr("/summary", "frames", std::int64_t{2});
        f.release();
        f.commit(); // a released file commits as it is
    }
    std::vector<hsize_t> dims;
    const auto x = serial_read(file, "/final/position", dims);
    REQUIRE(dims == std::vector<hsize_t>{static_cast<hsize_t>(n), 3});
    const auto t = serial_read(file, "/traj/x", dims);
    REQUIRE(dims == std::vector<hsize_t>{2, static_cast<hsize_t>(n), 3});
    for (GlobalId id = 0; id < n; ++id)
        for (int c = 0; c < 3; ++c) {
            const auto k = static_cast<std::size_t>(id * 3 + c);
            CHECK(x[k] == value(id, c));
            CHECK(t[3 * static_cast<std::size_t>(n) + k] == value(id, c));
        }
    H5File r = H5File::open_read(MPI_COMM_WORLD, file);
    CHECK(r.attr_int64("/summary", "frames") == 2);
    // a released file that is never committed is removed like an open one
    const fs::path gone = name("released-gone");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, gone);
        f.write_by_id("/a", ids, pos, 3, n, "m");
        f.release();
    }
    MPI_Barrier(MPI_COMM_WORLD);
    CHECK_FALSE(fs::exists(fs::path(gone.string() + ".tmp")));
    CHECK_FALSE(fs::exists(gone));
}

TEST_CASE("write_by_id refuses an id repeated on one rank in any round", "[output][mpi]") {
    const std::int64_t n = 30011; // several rounds; the repeat is in a late one
    auto ids = my_ids(n);
    std::vector<double> rows(ids.size(), 1.0);
    // the rank holding id n - 7 gives it twice, and no id n - 5
    const auto a = std::find(ids.begin(), ids.end(), GlobalId{n - 7});
    const auto b = std::find(ids.begin(), ids.end(), GlobalId{n - 5});
    H5File f = H5File::create_atomic(MPI_COMM_WORLD, name("repeat_id"));
    if (world_size() == 1 || (a != ids.end() && b != ids.end())) {
        *b = n - 7;
    } else if (a != ids.end()) { // n - 5 is another rank's: give that one's id up there
        ids.push_back(n - 7);
        rows.push_back(1.0);
    } else if (b != ids.end()) {
        ids.erase(b);
        rows.pop_back();
    }
    CHECK_THROWS_AS(f.write_by_id("/a", ids, rows, 1, n, ""), std::invalid_argument);
    CHECK_FALSE(f.exists("/a"));
}

TEST_CASE("a trajectory frame with a repeated id is refused and leaves the series as it was",
          "[output][mpi]") {
    const std::int64_t n = 20011; // several rounds of 3-value rows on every rank count
    const auto ids = my_ids(n);
    const std::vector<double> rows = rows_of(ids);
    const fs::path file = name("series_repeat");
    {
        H5File f = H5File::create_atomic(MPI_COMM_WORLD, file);
        auto s = f.series("/traj/x", 3, n, "m");
        s.append(ids, rows, 0.0);
        // id n - 1 given twice (by one rank or by two) in place of n - 2: in the last round
        auto bad = ids;
        const auto prev = std::find(bad.begin(), bad.end(), GlobalId{n - 2});
        if (prev != bad.end()) *prev = n - 1;
        CHECK_THROWS_AS(s.append(bad, rows, 1.0), std::invalid_argument);
        CHECK(s.frames() == 1);
        s.append(ids, rows, 2.0);
        CHECK(s.frames() == 2);
        f.commit();
    }
    std::vector<hsize_t> dims;
    const auto x = serial_read(file, "/traj/x", dims);
    REQUIRE(dims == std::vector<hsize_t>{2, static_cast<hsize_t>(n), 3});
    const auto t = serial_read(file, "/traj/time", dims);
    CHECK(t == std::vector<double>{0.0, 2.0});
    for (GlobalId id = 0; id < n; ++id)
        for (int c = 0; c < 3; ++c)
            CHECK(x[3 * static_cast<std::size_t>(n) + static_cast<std::size_t>(id * 3 + c)] ==
                  value(id, c));
}
