#include "millwear/core/error.hpp"
#include "millwear/liner/lifter_grid.hpp"

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <unistd.h>

using mw::Real;
using namespace mw::liner;

namespace {

const std::string mesh_dir = std::string(MW_SOURCE_DIR) + "/mesh/";

std::string write_text(const std::string& name, const std::string& text) {
    const std::string p = "/tmp/mw_liner_test_" + std::to_string(::getpid()) + "_" + name;
    std::ofstream(p) << text;
    return p;
}

template <class F> void expect_input_error(F&& f, const std::string& key, std::int64_t line = -1) {
    try {
        f();
        FAIL("no InputError");
    } catch (const mw::InputError& e) {
        INFO(e.what());
        CHECK(e.key() == key);
        if (line >= 0) CHECK(e.line() == line);
    }
}

} // namespace

TEST_CASE("profile tables of mesh/ are read in metres", "[liner][profile]") {
    const Profile leth = read_profile_csv(mesh_dir + "lethabo/unworn.csv");
    REQUIRE(leth.s.size() == 43);
    CHECK(leth.s.front() == 0);
    CHECK(leth.s.back() == Approx(0.422));
    CHECK(leth.h.front() == Approx(0.01));
    CHECK(*std::max_element(leth.h.begin(), leth.h.end()) == Approx(0.0515));
    const Profile mat = read_profile_csv(mesh_dir + "matimba/unworn.csv");
    CHECK(mat.s.back() == Approx(0.358));
    const Profile sq = read_profile_csv(mesh_dir + "moys/square22.csv");
    const Profile rect = rectangle_profile(0.022, 0.022);
    REQUIRE(sq.s.size() == rect.s.size());
    for (std::size_t i = 0; i < sq.s.size(); ++i) {
        CHECK(sq.s[i] == Approx(rect.s[i]));
        CHECK(sq.h[i] == Approx(rect.h[i]));
    }
    const Profile tz = read_profile_csv(mesh_dir + "valderrama/trapezoid.csv");
    const Profile tz2 = trapezoid_profile(0.024, 0.012, 75, 75);
    REQUIRE(tz.s.size() == 4);
    REQUIRE(tz2.s.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) {
        CHECK(tz.s[i] == Approx(tz2.s[i]).margin(1e-9));
        CHECK(tz.h[i] == Approx(tz2.h[i]).margin(1e-9));
    }
    CHECK(tz2.s[1] == Approx(0.012 / std::tan(75 * mw::pi / 180)));
    // A 90 degree face is a flank: no node on the shell at that end.
    const Profile half = trapezoid_profile(0.03, 0.01, 90, 60);
    CHECK(half.s.size() == 3);
    CHECK(half.h.front() == 0.01);
}

TEST_CASE("resampling: uniform, corners (cosine graded), keep", "[liner][profile]") {
    const Profile tz = trapezoid_profile(0.024, 0.012, 75, 75);
    REQUIRE(profile_corners(tz) == std::vector<int>{1, 2});
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 3;
    const LifterGrid g = make_grid(tz, 0.11, opt);
    REQUIRE(g.n() == 19);
    REQUIRE(g.m() == 3);
    CHECK(g.z_nodes.back() == 0.11);
    // The corners are nodes; s increases; heights follow the profile.
    int corner_hits = 0;
    for (int i = 0; i <= g.n(); ++i) {
        if (i > 0) CHECK(g.s_nodes[i] > g.s_nodes[i - 1]);
        corner_hits += g.s_nodes[i] == tz.s[1] || g.s_nodes[i] == tz.s[2];
        const Real s = g.s_nodes[i];
        const Real expect = s < tz.s[1]   ? 0.012 * s / tz.s[1]
                            : s > tz.s[2] ? 0.012 * (0.024 - s) / (0.024 - tz.s[2])
                                          : 0.012;
        CHECK(g.h[g.index(i, 2)] == Approx(expect).margin(1e-15));
    }
    CHECK(corner_hits == 2);
    // Cells spread by length (pieces 3.2, 17.6, 3.2 mm of 24 mm; 16 extra cells) and graded:
    // the top piece's first cell is smaller than its middle cell.
    int top_cells = 0;
    for (int i = 0; i < g.n(); ++i)
        top_cells += g.s_nodes[i] >= tz.s[1] && g.s_nodes[i + 1] <= tz.s[2];
    CHECK(top_cells == 13); // 1 + floor(16 * 17.57 / 24) = 12, plus the largest remainder
    const auto first_top =
        std::find(g.s_nodes.begin(), g.s_nodes.end(), tz.s[1]) - g.s_nodes.begin();
    CHECK(g.s_nodes[first_top + 1] - g.s_nodes[first_top] <
          0.5 * (g.s_nodes[first_top + 6] - g.s_nodes[first_top + 5]));
    opt.resample = Resample::uniform;
    const LifterGrid u = make_grid(tz, 0.11, opt);
    for (int i = 0; i < u.n(); ++i) {
        CHECK(u.s_nodes[i + 1] - u.s_nodes[i] == Approx(0.024 / 19));
    }
    opt.resample = Resample::keep;
    const LifterGrid k = make_grid(tz, 0.11, opt);
    CHECK(k.s_nodes == tz.s);
    opt.resample = Resample::corners;
    opt.segments = 2;
    expect_input_error([&] { make_grid(tz, 0.11, opt); }, "lifters.segments");
    opt.segments = 0;
    opt.resample = Resample::uniform;
    expect_input_error([&] { make_grid(tz, 0.11, opt); }, "lifters.segments");
    opt.segments = 5;
    opt.axial_segments = 0;
    expect_input_error([&] { make_grid(tz, 0.11, opt); }, "lifters.axial_segments");
}

TEST_CASE("bad profile tables and shapes are refused", "[liner][profile]") {
    const std::string dec = write_text("dec.csv", "# c\ns_cm,h_cm\n0,1\n2,1\n1.5,1\n");
    expect_input_error([&] { read_profile_csv(dec); }, "s_cm", 5);
    const std::string col = write_text("col.csv", "s_cm,height_cm\n0,1\n1,1\n");
    expect_input_error([&] { read_profile_csv(col); }, "height_cm", 1);
    const std::string unit = write_text("unit.csv", "s_in,h_cm\n0,1\n1,1\n");
    expect_input_error([&] { read_profile_csv(unit); }, "s_in", 1);
    const std::string num = write_text("num.csv", "s_mm,h_mm\n0,1\n1,x\n");
    expect_input_error([&] { read_profile_csv(num); }, "h_mm", 3);
    const std::string one = write_text("one.csv", "s_m,h_m\n0,1\n");
    expect_input_error([&] { read_profile_csv(one); }, "rows");
    expect_input_error([&] { read_profile_csv("/nonexistent/p.csv"); }, "file");
    expect_input_error([] { rectangle_profile(-0.01, 0.02); }, "lifters.shape.width");
    expect_input_error([] { rectangle_profile(0.01, 0); }, "lifters.shape.height");
    expect_input_error([] { trapezoid_profile(0.02, 0.01, 95, 75); }, "lifters.shape.front_angle");
    expect_input_error([] { trapezoid_profile(0.02, 0.01, 75, 0); }, "lifters.shape.back_angle");
    expect_input_error([] { trapezoid_profile(0.005, 0.01, 45, 45); }, "lifters.shape.width");
    for (const auto& p : {dec, col, unit, num, one}) std::remove(p.c_str());
}

TEST_CASE("height table h(s, z) and node motion under wear", "[liner][grid]") {
    const std::string t = write_text("table.csv", "# h(s, z) in mm\n"
                                                  "s_mm,0,50,100\n"
                                                  "0,10,12,14\n"
                                                  "10,20,22,24\n"
                                                  "30,10,12,14\n");
    const HeightTable tab = read_height_table_csv(t);
    REQUIRE(tab.z.size() == 3);
    GridOptions opt;
    opt.resample = Resample::keep;
    const LifterGrid g = make_grid(tab, 0.1, opt);
    REQUIRE(g.n() == 2);
    REQUIRE(g.m() == 2);
    CHECK(g.h[g.index(1, 2)] == Approx(0.024));
    CHECK(g.s[g.index(2, 1)] == Approx(0.03));
    opt.resample = Resample::uniform;
    opt.segments = 6;
    opt.axial_segments = 4;
    const LifterGrid u = make_grid(tab, 0.1, opt);
    // s = 5 mm, z = 25 mm: bilinear 0.5 (10 + 20)/2 + ... = 16 mm.
    CHECK(u.s_nodes[1] == Approx(0.005));
    CHECK(u.h[u.index(1, 1)] == Approx(0.016));
    expect_input_error([&] { make_grid(tab, 0.2, opt); }, "z");
    std::remove(t.c_str());

    // Vertical: s stays. Radial: the node slides on the line through the pivot (4.17).
    GridOptions ro;
    ro.segments = 4;
    ro.discretisation = Discretisation::radial;
    ro.pivot_s = 0.011;
    ro.pivot_h = -0.05;
    LifterGrid r = make_grid(rectangle_profile(0.022, 0.022), 0.023, ro);
    LifterGrid v = make_grid(rectangle_profile(0.022, 0.022), 0.023, GridOptions{});
    std::vector<Real> lower(r.h.size());
    for (std::size_t q = 0; q < lower.size(); ++q) lower[q] = r.h[q] - 0.004;
    r.set_heights(lower);
    v.set_heights(std::vector<Real>(v.h.size(), 0.018));
    CHECK(v.s == v.s0);
    for (std::size_t q = 0; q < r.h.size(); ++q) {
        CHECK(r.h[q] == Approx(0.018));
        // (s, h), (s0, h0) and the pivot are collinear.
        const Real cross = (r.s[q] - ro.pivot_s) * (r.h0[q] - ro.pivot_h) -
                           (r.s0[q] - ro.pivot_s) * (r.h[q] - ro.pivot_h);
        CHECK(std::abs(cross) < 1e-15);
    }
    CHECK(r.s[r.index(0, 0)] > r.s0[r.index(0, 0)]); // the leading node moved toward the pivot
    CHECK_THROWS_AS(r.set_heights(std::vector<Real>(3, 0.0)), std::invalid_argument);
    ro.pivot_h = 0.022;
    expect_input_error([&] { make_grid(rectangle_profile(0.022, 0.022), 0.023, ro); },
                       "lifters.pivot");
}

TEST_CASE("the files of `millwear wear` are profiles and height tables", "[liner][profile]") {
    // 2D output of the wear tool (metres): y_new is the profile, y_old is not.
    const std::string out2 = write_text("worn.csv", "s,y_old,y_new\n0,0.02,0.019\n0.01,0.02,"
                                                    "0.0185\n0.02,0.02,0.0195\n");
    const Profile w = read_profile_csv(out2);
    CHECK(w.s == std::vector<Real>{0, 0.01, 0.02});
    CHECK(w.h == std::vector<Real>{0.019, 0.0185, 0.0195});
    CHECK_FALSE(is_height_table_csv(out2));
    // its input (s, y in metres) and the unit columns in either order
    const Profile in = read_profile_csv(write_text("in.csv", "s,y\n0,0.02\n0.01,0.03\n"));
    CHECK(in.h[1] == 0.03);
    const Profile swapped = read_profile_csv(write_text("sw.csv", "h_mm,s_cm\n5,0\n7,2\n"));
    CHECK(swapped.s[1] == Approx(0.02));
    CHECK(swapped.h[1] == Approx(0.007));
    // half of the wear output, a second height, a 3D table as a profile, an unnamed column
    const std::string old_only = write_text("old.csv", "s,y_old\n0,1\n1,1\n");
    expect_input_error([&] { read_profile_csv(old_only); }, "y_old", 1);
    const std::string two_h = write_text("twoh.csv", "s_mm,h_mm,y\n0,1,1\n1,1,1\n");
    expect_input_error([&] { read_profile_csv(two_h); }, "y", 1);
    const std::string three_d = write_text("3d.csv", "s,z,y\n0,0,1\n1,0,1\n");
    expect_input_error([&] { read_profile_csv(three_d); }, "z", 1);
    const std::string extra = write_text("extra.csv", "s_m,h_m,\n0,1,\n1,1,\n");
    expect_input_error([&] { read_profile_csv(extra); }, "column 3", 1);

    // 3D output of the wear tool: one node per row, any order.
    const std::string out3 = write_text("worn3.csv", "s,z,y_old,y_new\n"
                                                     "0.01,0.1,1,0.5\n0,0,1,0.1\n0,0.1,1,0.2\n"
                                                     "0.01,0,1,0.3\n");
    REQUIRE(is_height_table_csv(out3));
    const HeightTable t = read_height_table_csv(out3);
    CHECK(t.s == std::vector<Real>{0, 0.01});
    CHECK(t.z == std::vector<Real>{0, 0.1});
    CHECK(t.h == std::vector<Real>{0.1, 0.2, 0.3, 0.5});
    const HeightTable mm = read_height_table_csv(
        write_text("mm3.csv", "z_mm,s_mm,h_mm\n0,0,1\n0,10,2\n100,0,3\n100,10,4\n"));
    CHECK(mm.h == std::vector<Real>{0.001, 0.003, 0.002, 0.004});
    const std::string dup = write_text("dup3.csv", "s,z,y\n0,0,1\n0,0,2\n1,0,1\n1,1,1\n");
    expect_input_error([&] { read_height_table_csv(dup); }, "s", 3); // (0, 0) twice
    const std::string twice = write_text("tw3.csv", "s,z,y\n0,0,1\n0,0,2\n1,1,1\n1,0,1\n0,1,1\n"
                                                    "1,1,1\n");
    expect_input_error([&] { read_height_table_csv(twice); }, "rows");
    const std::string no_z = write_text("noz.csv", "s_m,h_m\n0,1\n1,1\n");
    expect_input_error([&] { read_height_table_csv(no_z); }, "header", 1);
}

TEST_CASE("corner resampling: graded or uniform cells inside each piece", "[liner][grid]") {
    GridOptions opt;
    opt.resample = Resample::corners;
    opt.segments = 22;
    const Profile square = rectangle_profile(0.022, 0.022);
    // graded (the default): cosine-graded, 0.112 mm at the corners to 1.565 mm in the middle
    const LifterGrid g = make_grid(square, 0.023, opt);
    REQUIRE(g.n() == 22);
    Real lo = 1, hi = 0;
    for (int i = 0; i < g.n(); ++i) {
        lo = std::min(lo, g.s_nodes[i + 1] - g.s_nodes[i]);
        hi = std::max(hi, g.s_nodes[i + 1] - g.s_nodes[i]);
    }
    CHECK(lo == Approx(0.011 * (1 - std::cos(mw::pi / 22))));
    CHECK(hi == Approx(0.022 * std::sin(mw::pi / 44) * std::sin(21 * mw::pi / 44)));
    // uniform: 22 cells of 1 mm
    opt.spacing = Spacing::uniform;
    const LifterGrid u = make_grid(square, 0.023, opt);
    REQUIRE(u.n() == 22);
    for (int i = 0; i < u.n(); ++i) CHECK(u.s_nodes[i + 1] - u.s_nodes[i] == Approx(0.001));
    // a trapezoid keeps its corners as nodes; each piece's cells are equal
    const Profile tz = trapezoid_profile(0.024, 0.005, 45, 60);
    opt.segments = 16;
    const LifterGrid t = make_grid(tz, 0.11, opt);
    for (const Real corner : tz.s)
        CHECK(std::find_if(t.s_nodes.begin(), t.s_nodes.end(), [&](Real s) {
                  return std::abs(s - corner) < 1e-12;
              }) != t.s_nodes.end());
    for (std::size_t q = 0; q + 1 < tz.s.size(); ++q) {
        std::vector<Real> cells;
        for (int i = 0; i < t.n(); ++i)
            if (t.s_nodes[i] >= tz.s[q] - 1e-12 && t.s_nodes[i + 1] <= tz.s[q + 1] + 1e-12)
                cells.push_back(t.s_nodes[i + 1] - t.s_nodes[i]);
        REQUIRE_FALSE(cells.empty());
        for (Real c : cells) CHECK(c == Approx(cells.front()));
    }
}
