#include "millwear/core/error.hpp"
#include "millwear/geometry/mesh_check.hpp"
#include "millwear/geometry/mesh_io.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/liner/profile_ops.hpp"

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <random>
#include <unistd.h>

using mw::Real;
using mw::Vec3;
using namespace mw::liner;
using mw::geometry::WallContact;
using mw::geometry::WallKind;

namespace {

const std::string mesh_dir = std::string(MW_SOURCE_DIR) + "/mesh/";

Vec3 rotate_z(const Vec3& p, Real a) {
    return {std::cos(a) * p.x() - std::sin(a) * p.y(), std::sin(a) * p.x() + std::cos(a) * p.y(),
            p.z()};
}

Real mill_angle(const Vec3& p) {
    return std::atan2(-p.x(), p.y());
}

/// Moys mill: D = 0.55 m, L = 0.023 m, 12 square lifters 22 mm, 19 segments, 2 axial cells.
MillLiner moys(Real theta0_deg = 10) {
    MillConfig cfg;
    cfg.radius = 0.275;
    cfg.length = 0.023;
    cfg.n_lifters = 12;
    cfg.theta0_deg = theta0_deg;
    cfg.shell_material = 1;
    cfg.end_wall_material = 2;
    cfg.lifter_material = 3;
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 2;
    return MillLiner(cfg, make_grid(read_profile_csv(mesh_dir + "moys/square22.csv"), 0.023, opt));
}

/// Valderrama mill: D = 0.28 m, L = 0.11 m, 16 trapezoids (no flanks), 3 axial cells.
MillLiner valderrama() {
    MillConfig cfg;
    cfg.radius = 0.14;
    cfg.length = 0.11;
    cfg.n_lifters = 16;
    cfg.theta0_deg = -3;
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 3;
    return MillLiner(cfg,
                     make_grid(read_profile_csv(mesh_dir + "valderrama/trapezoid.csv"), 0.11, opt));
}

std::vector<WallContact> lookup(const MillLiner& m, const Vec3& c, Real r, Real phi, Real omega,
                                bool lifters_only) {
    std::vector<WallContact> out;
    m.for_each_contact(c, r, phi, omega, [&](const WallContact& w) {
        if (!lifters_only || w.kind == WallKind::lifter) out.push_back(w);
    });
    return out;
}

/// Brute force: every facet of every lifter in the lab frame, one patch per lifter.
std::vector<WallContact> brute(const mw::geometry::SurfaceMesh& lab, const MillLiner& m,
                               const Vec3& c, Real r, Real omega) {
    std::vector<WallContact> out;
    std::array<mw::geometry::SurfaceContact, mw::geometry::max_contacts_per_patch> found;
    for (int p = 0; p < lab.n_patches(); ++p) {
        const int n = mw::geometry::surface_contacts(lab, lab.patch_triangles(p), c, r, found);
        for (int q = 0; q < n; ++q) {
            const auto& s = found[q];
            REQUIRE(s.triangle / m.facets_per_lifter() == p);
            out.push_back(WallContact{3 + s.key, s.triangle, 3, WallKind::lifter, s.point, s.normal,
                                      s.overlap,
                                      Vec3(-omega * s.point.y(), omega * s.point.x(), 0)});
        }
    }
    return out;
}

void compare_lookup_with_brute_force(const MillLiner& m, std::uint64_t seed, int rotations,
                                     int points_per_rotation, int& n_with_contact) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<Real> unit(0, 1);
    const Real R = m.radius(), L = m.length();
    for (int rot = 0; rot < rotations; ++rot) {
        const Real phi = rot == 0 ? 0 : (rot == 1 ? 1234.5 : 2 * mw::pi * unit(rng));
        const Real omega = 3.0;
        const auto lab = m.lifters_mesh(phi);
        REQUIRE(lab.n_patches() == m.n_lifters());
        for (int q = 0; q < points_per_rotation; ++q) {
            const Real r = 0.002 + 0.02 * unit(rng);
            const Real rho = R - m.h_max() - r + (m.h_max() + 0.7 * r) * unit(rng);
            const Real th = 2 * mw::pi * unit(rng);
            const Vec3 c(-rho * std::sin(th), rho * std::cos(th),
                         -0.2 * r + (L + 0.4 * r) * unit(rng));
            const auto a = lookup(m, c, r, phi, omega, true);
            const auto b = brute(lab, m, c, r, omega);
            CAPTURE(phi, c.transpose(), r);
            REQUIRE(a.size() == b.size());
            n_with_contact += a.empty() ? 0 : 1;
            for (std::size_t k = 0; k < a.size(); ++k) {
                CHECK(a[k].slot == b[k].slot);
                CHECK(a[k].facet == b[k].facet);
                CHECK((a[k].point - b[k].point).norm() < 1e-12);
                CHECK((a[k].normal - b[k].normal).norm() < 1e-9);
                CHECK(std::abs(a[k].overlap - b[k].overlap) < 1e-12);
                CHECK((a[k].wall_velocity - b[k].wall_velocity).norm() < 1e-11);
                CHECK(a[k].material == 0 + m.config().lifter_material);
                CHECK(a[k].slot < m.n_slots());
                CHECK(a[k].facet < m.n_facets());
            }
        }
    }
}

} // namespace

TEST_CASE("mill liner: facet numbering, cells and flanks", "[liner][mill]") {
    const MillLiner m = moys();
    const int n = 19, mz = 2;
    REQUIRE(m.n_lifters() == 12);
    REQUIRE(m.facets_per_lifter() == 2 * n * mz + 2 * mz + 2 * mz);
    CHECK(m.n_facets() == 12 * m.facets_per_lifter());
    CHECK(m.n_slots() == 3 + 4 * 12 * m.facets_per_lifter());
    CHECK(m.h_max() == Approx(0.022));
    CHECK(m.wall_free_radius() <= 0.275 - 0.022);
    CHECK(m.wall_free_radius() > 0.275 - 0.0221);
    Real area_top = 0;
    for (int f = 0; f < m.n_facets(); ++f) {
        const auto& fi = m.facet(f);
        CHECK(fi.lifter == f / m.facets_per_lifter());
        const int local = f % m.facets_per_lifter();
        if (local < 2 * n * mz) {
            CHECK(fi.i == local / 2 / mz);
            CHECK(fi.j == local / 2 % mz);
            if (fi.lifter == 0) area_top += fi.area;
        } else if (local < 2 * n * mz + 2 * mz) {
            CHECK(fi.i == -1);
        } else {
            CHECK(fi.i == n);
        }
        CHECK(fi.area > 0);
    }
    Real cells = 0;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < mz; ++j) cells += m.cell_area(i, j);
    }
    CHECK(cells == Approx(area_top).epsilon(1e-14));
    CHECK(m.cell_area(0, 1) ==
          Approx(m.facet(2 * (0 * mz + 1)).area + m.facet(2 * (0 * mz + 1) + 1).area));
    // Top of one lifter: chords of the arc of 22 mm at radius R - h, times L.
    const Real rho = 0.275 - 0.022, dth = 0.022 / 0.275;
    CHECK(area_top == Approx(2 * rho * std::sin(dth / 2) * 0.023).epsilon(1e-3));
    // Leading edge of lifter 0 at theta0 = 10 degrees (node (0, 0) is vertex 0), at rotation 0.
    CHECK(mill_angle(m.reference_lifter().vertex(0)) == Approx(10 * mw::pi / 180));
    CHECK(std::hypot(m.reference_lifter().vertex(0).x(), m.reference_lifter().vertex(0).y()) ==
          Approx(0.275 - 0.022));
    // The lab mesh of the lifters passes the CGAL check; normals face the axis on top.
    const auto lab = m.lifters_mesh(0.3);
    const auto chk = mw::geometry::check_mesh_cgal(lab);
    INFO(chk.describe());
    CHECK(chk.valid());
    for (int t = 0; t < 2 * n * mz; ++t) {
        const Vec3 c = lab.vertex(lab.triangle(t)[0]);
        CHECK(lab.normal(t).dot(Vec3(-c.x(), -c.y(), 0)) > 0);
    }
}

TEST_CASE("all N lifters are congruent", "[liner][mill]") {
    for (const MillLiner& m : {moys(), valderrama()}) {
        for (const Real phi : {0.0, 0.77, -5.0}) {
            const auto ref = m.lifter_mesh(0, phi);
            for (int k = 0; k < m.n_lifters(); ++k) {
                const auto mk = m.lifter_mesh(k, phi);
                REQUIRE(mk.n_vertices() == ref.n_vertices());
                REQUIRE(mk.triangles() == ref.triangles());
                Real worst = 0;
                for (int v = 0; v < mk.n_vertices(); ++v) {
                    const Vec3 back = rotate_z(mk.vertex(v), -k * m.pitch_angle());
                    worst = std::max(worst, (back - Vec3(ref.vertex(v))).norm());
                }
                CHECK(worst < 1e-12);
                // Leading edge angle of lifter k.
                const Real expect = m.leading_edge_angle(k, phi);
                const Real got = mill_angle(mk.vertex(0));
                CHECK(std::abs(std::remainder(got - expect, 2 * mw::pi)) < 1e-12 + 2e-9);
            }
        }
    }
}

TEST_CASE("sector lookup equals a brute-force test of all facets", "[liner][mill]") {
    int hits = 0;
    compare_lookup_with_brute_force(moys(), 11, 12, 400, hits);
    CHECK(hits > 1000);
    hits = 0;
    compare_lookup_with_brute_force(valderrama(), 12, 12, 400, hits);
    CHECK(hits > 1000);
}

TEST_CASE("a ball resting in a lifter pocket", "[liner][mill]") {
    const MillLiner m = moys(0);
    const Real R = 0.275, r = 0.01, omega = 2.5;
    // Ball on the shell, touching the leading flank of lifter 3 (leading edge at 3 * 30 deg +
    // phi), centre at mill angle slightly ahead of the flank, z mid-length.
    for (const Real phi : {0.0, 0.4, 3.0, 100.0}) {
        const Real theta_edge = m.leading_edge_angle(3, phi);
        const Real rho = R - r + 1e-4; // overlap 1e-4 with the shell
        const Real gap = 0.0095;       // distance of the centre to the flank plane
        const Real th = theta_edge + std::asin(gap / rho);
        const Vec3 c(-rho * std::sin(th), rho * std::cos(th), 0.0115);
        const auto all = lookup(m, c, r, phi, omega, false);
        REQUIRE(all.size() == 2);
        const WallContact& shell = all[0];
        const WallContact& flank = all[1];
        CHECK(shell.kind == WallKind::shell);
        CHECK(shell.slot == 0);
        CHECK(shell.overlap == Approx(1e-4));
        CHECK(shell.material == 1);
        CHECK(shell.wall_velocity.isApprox(omega * Vec3(-shell.point.y(), shell.point.x(), 0)));
        CHECK(flank.kind == WallKind::lifter);
        const int local = flank.facet - 3 * m.facets_per_lifter();
        CHECK(flank.slot ==
              3 + 4 * (3 * m.facets_per_lifter() + m.reference_lifter().surface(local)));
        CHECK(m.facet(flank.facet).lifter == 3);
        CHECK(m.facet(flank.facet).i == -1); // leading flank
        CHECK(flank.overlap == Approx(r - gap).epsilon(1e-9));
        // Normal points from the ball back toward the lifter: against e_theta at the flank.
        const Vec3 e_theta(-std::cos(theta_edge), -std::sin(theta_edge), 0);
        CHECK(flank.normal.dot(e_theta) == Approx(-1).epsilon(1e-12));
        CHECK(flank.wall_velocity.isApprox(omega * Vec3(-flank.point.y(), flank.point.x(), 0)));
    }
    // End walls rotate with the mill; the axis region has no wall at all.
    const auto ends = lookup(m, Vec3(0.1, 0.05, 0.004), 0.005, 0.2, omega, false);
    REQUIRE(ends.size() == 1);
    CHECK(ends[0].kind == WallKind::end_wall);
    CHECK(ends[0].slot == 1);
    CHECK(ends[0].overlap == Approx(0.001));
    CHECK(ends[0].normal.isApprox(Vec3(0, 0, -1)));
    CHECK(ends[0].wall_velocity.isApprox(Vec3(-omega * 0.05, omega * 0.1, 0)));
    const auto far_end = lookup(m, Vec3(0.1, 0.05, 0.020), 0.005, 0.2, omega, false);
    REQUIRE(far_end.size() == 1);
    CHECK(far_end[0].slot == 2);
    CHECK(far_end[0].overlap == Approx(0.002));
    CHECK(lookup(m, Vec3(0.05, 0, 0.01), 0.005, 0.2, omega, false).empty());
}

TEST_CASE("lifters wider than the pitch, taller than the radius or with decreasing s are refused",
          "[liner][mill]") {
    MillConfig cfg;
    cfg.radius = 0.275;
    cfg.length = 0.023;
    cfg.n_lifters = 12;
    cfg.source = "case.toml";
    const GridOptions opt;
    auto build = [&](const Profile& p) { return MillLiner(cfg, make_grid(p, 0.023, opt)); };
    auto refused = [&](auto&& f, const std::string& needle) {
        try {
            f();
            FAIL("no InputError");
        } catch (const mw::InputError& e) {
            INFO(e.what());
            CHECK(e.file() == "case.toml");
            CHECK(std::string(e.what()).find(needle) != std::string::npos);
        }
    };
    // pitch = 2 pi 0.275 / 12 = 0.144 m
    refused([&] { build(rectangle_profile(0.15, 0.02)); }, "pitch");
    refused([&] { build(rectangle_profile(0.05, 0.3)); }, "R - clearance");
    cfg.clearance = 0.26;
    refused([&] { build(rectangle_profile(0.05, 0.02)); }, "R - clearance");
    cfg.clearance = 0;
    LifterGrid g = make_grid(rectangle_profile(0.022, 0.022), 0.023, opt);
    std::swap(g.s[g.index(3, 0)], g.s[g.index(4, 0)]);
    refused([&] { MillLiner(cfg, g); }, "increase");
    refused([&] { MillLiner(cfg, make_grid(rectangle_profile(0.022, 0.022), 0.05, opt)); },
            "mill length");
    cfg.radius = -1;
    refused([&] { build(rectangle_profile(0.022, 0.022)); }, "> 0");
}

TEST_CASE("worn heights rebuild the mesh; crossing nodes are a RunFailure", "[liner][mill]") {
    MillConfig cfg;
    cfg.radius = 0.275;
    cfg.length = 0.023;
    cfg.n_lifters = 12;
    GridOptions opt;
    opt.segments = 10;
    opt.discretisation = Discretisation::radial;
    opt.pivot_s = 0.011;
    opt.pivot_h = -0.02;
    MillLiner m(cfg, make_grid(rectangle_profile(0.022, 0.022), 0.023, opt));
    const int facets = m.n_facets();
    std::vector<Real> worn = m.grid().h;
    for (int i = 0; i <= m.grid().n(); ++i) {
        for (int j = 0; j <= m.grid().m(); ++j) worn[m.grid().index(i, j)] -= 0.0005 * i;
    }
    m.set_heights(worn);
    CHECK(m.n_facets() == facets);
    CHECK(m.h_max() == Approx(0.022));
    CHECK(m.grid().h[m.grid().index(10, 0)] == Approx(0.017));
    // The reference mesh follows the grid: node (10, 0) at radius R - h.
    const auto v = m.reference_lifter().vertex(static_cast<int>(m.grid().index(10, 0)));
    CHECK(std::hypot(v.x(), v.y()) == Approx(0.275 - 0.017));
    // Node 5 pushed far down makes it slide past its neighbours toward the pivot: invalid.
    std::vector<Real> bad = worn;
    bad[m.grid().index(2, 0)] = -0.019;
    CHECK_THROWS_AS(m.set_heights(bad), mw::RunFailure);
    CHECK(m.grid().h == worn); // unchanged after the failure
}

TEST_CASE("a liner's revision changes with its geometry and no two liners share one", "[liner]") {
    MillLiner a = moys(), b = moys();
    CHECK(a.revision() != b.revision());
    const std::uint64_t r0 = a.revision();
    MillLiner copy = a; // a copy is the same geometry
    CHECK(copy.revision() == r0);
    std::vector<Real> worn = a.grid().h;
    for (int i = a.grid().n() / 2; i <= a.grid().n(); ++i)
        for (int j = 0; j <= a.grid().m(); ++j) worn[a.grid().index(i, j)] -= 0.001;
    a.set_heights(worn); // the trailing half of the top a millimetre lower
    const std::uint64_t r1 = a.revision();
    CHECK(r1 != r0);
    a.add_static_mesh(mw::geometry::read_stl(mesh_dir + "valderrama/deflector.stl"), 2);
    CHECK(a.revision() != r1);
}

TEST_CASE("Valderrama deflector plate as a static mesh", "[liner][mill]") {
    const auto plate = mw::geometry::read_mesh(mesh_dir + "valderrama/deflector.stl");
    const auto chk = mw::geometry::check_mesh_cgal(plate);
    INFO(chk.describe());
    CHECK(chk.valid());
    CHECK(chk.closed);
    CHECK(chk.signed_volume == Approx(0.005 * 0.1 * 0.11).epsilon(1e-9));
    MillLiner m = valderrama();
    m.add_static_mesh(plate, 7);
    CHECK(m.n_slots() == 3 + 4 * 16 * m.facets_per_lifter() + 4 * 12);
    CHECK(m.n_facets() == 16 * m.facets_per_lifter() + 12);
    const auto got = lookup(m, Vec3(-0.098, 0.0, 0.05), 0.0025, 1.0, 2.0, false);
    REQUIRE(got.size() == 1);
    CHECK(got[0].kind == WallKind::static_mesh);
    CHECK(got[0].slot == 3 + 4 * 16 * m.facets_per_lifter() +
                             4 * plate.surface(got[0].facet - 16 * m.facets_per_lifter()));
    CHECK(got[0].facet >= 16 * m.facets_per_lifter());
    CHECK(m.facet(got[0].facet).lifter == -1);
    CHECK(got[0].material == 7);
    CHECK(got[0].overlap == Approx(0.0005));
    CHECK(got[0].wall_velocity.norm() == 0);
}

TEST_CASE("Eskom profiles and a 3D height table build valid mills with an exact lookup",
          "[liner][mill]") {
    // Lethabo: D = 4.267 m, 30 lifters, the profile's own 43 nodes, 4 axial cells.
    MillConfig cfg;
    cfg.radius = 4.267 / 2;
    cfg.length = 5.79;
    cfg.n_lifters = 30;
    cfg.theta0_deg = 45;
    GridOptions opt;
    opt.resample = Resample::keep;
    opt.axial_segments = 4;
    const MillLiner leth(
        cfg, make_grid(read_profile_csv(mesh_dir + "lethabo/unworn.csv"), cfg.length, opt));
    CHECK(leth.grid().n() == 42);
    CHECK(leth.h_max() == Approx(0.0515));
    CHECK(leth.facets_per_lifter() == 2 * 42 * 4 + 2 * 4 + 2 * 4);
    int hits = 0;
    compare_lookup_with_brute_force(leth, 21, 3, 300, hits);
    CHECK(hits > 100);
    // Matimba: D = 4.740 m, 40 lifters, 73 divisions by the corner rule.
    cfg.radius = 4.740 / 2;
    cfg.length = 7.4;
    cfg.n_lifters = 40;
    opt.resample = Resample::corners;
    opt.segments = 73;
    opt.axial_segments = 2;
    const MillLiner mat(
        cfg, make_grid(read_profile_csv(mesh_dir + "matimba/unworn.csv"), cfg.length, opt));
    CHECK(mat.grid().n() == 73);
    hits = 0;
    compare_lookup_with_brute_force(mat, 22, 3, 300, hits);
    CHECK(hits > 100);
    // A lifter whose height and front slope change along the mill (3D height table).
    const std::string table = "/tmp/mw_liner_test_3d_" + std::to_string(::getpid()) + ".csv";
    {
        std::ofstream f(table);
        f << "# h(s, z), mm\ns_mm,0,5,11.5,23\n"
             "0,10,12,16,22\n8,20,18,22,25\n15,22,20,18,24\n22,14,12,10,8\n";
    }
    MillConfig mc;
    mc.radius = 0.275;
    mc.length = 0.023;
    mc.n_lifters = 12;
    GridOptions to;
    to.resample = Resample::keep;
    const MillLiner m3(mc, make_grid(read_height_table_csv(table), 0.023, to));
    std::remove(table.c_str());
    CHECK(m3.grid().m() == 3);
    CHECK(m3.h_max() == Approx(0.025));
    hits = 0;
    compare_lookup_with_brute_force(m3, 23, 6, 400, hits);
    CHECK(hits > 300);
}

TEST_CASE("a ball between two close lifters touches both (both sectors tested)", "[liner][mill]") {
    MillConfig cfg;
    cfg.radius = 0.275;
    cfg.length = 0.023;
    cfg.n_lifters = 12;
    GridOptions opt;
    opt.segments = 8;
    // pitch 0.1440 m of arc; the lifters leave a gap of about 6 mm of arc between them.
    const MillLiner m(cfg, make_grid(rectangle_profile(0.138, 0.02), 0.023, opt));
    int hits = 0;
    compare_lookup_with_brute_force(m, 31, 4, 500, hits);
    CHECK(hits > 500);
    // A ball of radius 5 mm in the middle of the gap between lifter 5's trailing edge (at
    // theta_5 - w/R) and lifter 4's leading edge (theta_4 = theta_5 - pitch) touches both flanks.
    const Real phi = 0.3;
    const Real gap_angle = m.leading_edge_angle(5, phi) - 0.5 * (2 * mw::pi / 12 + 0.138 / 0.275);
    const Real rho = 0.275 - 0.005;
    const Vec3 c(-rho * std::sin(gap_angle), rho * std::cos(gap_angle), 0.01);
    const auto got = lookup(m, c, 0.005, phi, 1.0, true);
    REQUIRE(got.size() == 2);
    CHECK(m.facet(got[0].facet).lifter != m.facet(got[1].facet).lifter);
    for (const auto& w : got) {
        const auto& fi = m.facet(w.facet);
        CHECK(((fi.lifter == 5 && fi.i == 8) || (fi.lifter == 4 && fi.i == -1)));
    }
}

TEST_CASE("interior heights may wear below the shell; flank nodes may not", "[liner][mill]") {
    MillConfig cfg;
    cfg.radius = 4.267 / 2;
    cfg.length = 5.79;
    cfg.n_lifters = 30;
    GridOptions opt;
    opt.resample = Resample::keep;
    MillLiner m(cfg, make_grid(read_profile_csv(mesh_dir + "lethabo/unworn.csv"), cfg.length, opt));
    std::vector<Real> h = m.grid().h;
    const auto valley = std::min_element(h.begin() + 2, h.end() - 2) - h.begin();
    REQUIRE(h[static_cast<std::size_t>(valley)] == 0);
    for (auto& y : h) y -= 0.005; // every node 5 mm lower: the valley at -5 mm
    m.set_heights(h);
    CHECK(m.grid().h[static_cast<std::size_t>(valley)] == Approx(-0.005));
    CHECK(mw::geometry::check_mesh_cgal(m.lifters_mesh(0.1)).valid());
    std::vector<Real> bad = h;
    bad[m.grid().index(0, 0)] = -0.001; // the leading flank would turn inside out
    CHECK_THROWS_AS(m.set_heights(bad), mw::RunFailure);
    CHECK(m.grid().h == h);
}

TEST_CASE("Lethabo: interior nodes may wear below the reference line, end nodes stay on the shell",
          "[liner][mill][wear]") {
    // cases/lethabo: D = 4.267 m, 30 double-wave lifters whose heights are measured from the
    // valley line (docs/validation.md §3); end nodes at 1 cm carry the flanks.
    MillConfig cfg;
    cfg.radius = 2.1335;
    cfg.length = 0.05;
    cfg.n_lifters = 30;
    GridOptions opt;
    opt.resample = Resample::keep;
    opt.axial_segments = 1;
    MillLiner m(cfg, make_grid(read_profile_csv(mesh_dir + "lethabo/unworn.csv"), 0.05, opt));
    const LifterGrid& g = m.grid();
    const std::vector<Real> floor = shell_floor(g);
    REQUIRE(floor.size() == g.h.size());
    for (int j = 0; j <= g.m(); ++j) {
        CHECK(floor[g.index(0, j)] == 0);
        CHECK(floor[g.index(g.n(), j)] == 0);
        for (int i = 1; i < g.n(); ++i) CHECK(std::isinf(floor[g.index(i, j)]));
    }
    // Worn 2 cm everywhere, clipped to the floors: the valley (s = 21 cm) at -2 cm, the ends at 0.
    std::vector<Real> worn = g.h;
    for (std::size_t q = 0; q < worn.size(); ++q) worn[q] = std::max(floor[q], worn[q] - 0.02);
    m.set_heights(worn);
    CHECK(m.grid().h[g.index(21, 0)] == Approx(-0.02));
    CHECK(m.grid().h[g.index(0, 0)] == 0);
    // An end node below its floor is refused, and the grid is left as it was.
    std::vector<Real> bad = worn;
    bad[g.index(0, 1)] = bad[g.index(0, 0)] = -0.001;
    CHECK_THROWS_AS(m.set_heights(bad), mw::RunFailure);
    CHECK(m.grid().h == worn);
}

TEST_CASE("lifter contacts do not depend on the rotations queried before (angle cache)",
          "[liner][mill]") {
    const MillLiner m = moys();
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<Real> unit(0, 1);
    const Real R = m.radius(), L = m.length();
    const Real phis[3] = {0.3, 2.9, -11.0};
    // each of these is only ever queried at one rotation; m at all three in turn
    const MillLiner fixed[3] = {moys(), moys(), moys()};
    std::vector<mw::geometry::SurfaceMesh> lab;
    for (const Real phi : phis) lab.push_back(m.lifters_mesh(phi));
    int compared = 0;
    for (int q = 0; q < 300; ++q) {
        const Real r = 0.004 + 0.01 * unit(rng);
        const Real rho = R - m.h_max() - r + (m.h_max() + 0.7 * r) * unit(rng);
        const Real th = 2 * mw::pi * unit(rng);
        const Vec3 c(-rho * std::sin(th), rho * std::cos(th), L * unit(rng));
        const Real phi = phis[q % 3];
        const auto a = lookup(m, c, r, phi, 2.0, true);
        const auto b = lookup(fixed[q % 3], c, r, phi, 2.0, true);
        const auto e = brute(lab[static_cast<std::size_t>(q % 3)], m, c, r, 2.0);
        REQUIRE(a.size() == b.size());
        REQUIRE(a.size() == e.size());
        for (std::size_t k = 0; k < a.size(); ++k) {
            CHECK((a[k].point - e[k].point).norm() < 1e-12);
            CHECK(a[k].slot == b[k].slot);
            CHECK(a[k].facet == b[k].facet);
            for (int d = 0; d < 3; ++d) { // bitwise
                CHECK(a[k].point[d] == b[k].point[d]);
                CHECK(a[k].normal[d] == b[k].normal[d]);
                CHECK(a[k].wall_velocity[d] == b[k].wall_velocity[d]);
            }
            CHECK(a[k].overlap == b[k].overlap);
            ++compared;
        }
    }
    CHECK(compared > 50);
}

TEST_CASE(
    "lifter_reachable is false only where no nearby ball at a nearby rotation touches a lifter",
    "[liner]") {
    // Balls near the shell of the Moys mill and of the Valderrama mill, each moved by up to
    // `reach` and the mill turned by up to `window`: wherever the moved ball touches a lifter,
    // lifter_reachable at the unmoved centre and rotation must be true. And it must rule out
    // most balls between the lifters (else the wall loop would gain nothing).
    for (const MillLiner& liner : {moys(), valderrama()}) {
        std::mt19937_64 rng(42);
        std::uniform_real_distribution<Real> u(0, 1);
        const Real R = liner.radius(), L = liner.length();
        const Real radius = 0.00335, reach = 0.00134, window = reach / R;
        int touching = 0, ruled_out = 0, n = 0;
        for (int trial = 0; trial < 20000; ++trial) {
            const Real rho = R - radius - (liner.h_max() + 2 * radius) * u(rng);
            const Real phi = 2 * mw::pi * u(rng), rot = 2 * mw::pi * u(rng);
            const Vec3 c(rho * std::cos(phi), rho * std::sin(phi), L * u(rng));
            const bool reachable = liner.lifter_reachable(c, radius, reach, rot, window);
            ++n;
            ruled_out += reachable ? 0 : 1;
            for (int k = 0; k < 8; ++k) {
                Vec3 d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
                d *= reach * u(rng) / std::max(d.norm(), Real(1e-12));
                const Real r2 = rot + window * (2 * u(rng) - 1);
                bool lifter = false;
                liner.for_each_contact(c + d, radius, r2, 1.0, [&](const WallContact& w) {
                    lifter = lifter || w.kind == WallKind::lifter;
                });
                touching += lifter ? 1 : 0;
                if (lifter && !reachable) FAIL("a ball in reach touches a lifter");
            }
        }
        CHECK(touching > 100);
        CHECK(ruled_out > n / 4);
    }
}

TEST_CASE("lifter_candidates' runs give the sector lookup's contacts bit for bit", "[liner]") {
    // Balls anywhere in the Moys and Valderrama mills (most near the lifters), each moved by up
    // to `reach` and the mill turned by up to `window`: the contacts found from the runs listed
    // at the unmoved centre and rotation are those of the sector lookup, field by field. The runs
    // hold fewer triangles than the sector lookup tests (else they would gain nothing).
    for (const MillLiner& liner : {moys(), valderrama()}) {
        std::mt19937_64 rng(7);
        std::uniform_real_distribution<Real> u(0, 1);
        const Real R = liner.radius(), L = liner.length();
        const Real radius = 0.00335, reach = 0.00134, window = reach / R;
        int lifter_contacts = 0, listed_triangles = 0, balls_listed = 0;
        std::vector<int> runs;
        for (int trial = 0; trial < 20000; ++trial) {
            const Real rho =
                trial % 10 == 0 ? R * u(rng) : R - radius - (liner.h_max() + 2 * radius) * u(rng);
            const Real phi = 2 * mw::pi * u(rng), rot = 2 * mw::pi * u(rng);
            const Vec3 c(rho * std::cos(phi), rho * std::sin(phi), L * (1.2 * u(rng) - 0.1));
            runs.clear();
            liner.lifter_candidates(c, radius, reach, rot, window, runs);
            for (std::size_t q = 0; q < runs.size();
                 q += 2 + static_cast<std::size_t>(runs[q + 1])) {
                REQUIRE(runs[q + 1] > 0);
                listed_triangles += runs[q + 1];
                if (q > 0) CHECK(runs[q] > runs[0]);
            }
            balls_listed += runs.empty() ? 0 : 1;
            for (int k = 0; k < 8; ++k) {
                Vec3 d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
                d *= reach * u(rng) / std::max(d.norm(), Real(1e-12));
                const Real r2 = rot + window * (2 * u(rng) - 1);
                std::vector<WallContact> full, listed;
                liner.for_each_contact(c + d, radius, r2, 1.3,
                                       [&](const WallContact& w) { full.push_back(w); });
                liner.for_each_contact(
                    c + d, radius, r2, 1.3, [&](const WallContact& w) { listed.push_back(w); },
                    LifterLookup::listed(runs));
                REQUIRE(listed.size() == full.size());
                for (std::size_t q = 0; q < full.size(); ++q) {
                    const WallContact &a = full[q], &b = listed[q];
                    const bool same = a.slot == b.slot && a.facet == b.facet &&
                                      a.material == b.material && a.kind == b.kind &&
                                      a.point == b.point && a.normal == b.normal &&
                                      a.overlap == b.overlap && a.wall_velocity == b.wall_velocity;
                    if (!same) FAIL("a listed contact differs from the sector lookup's");
                    lifter_contacts += a.kind == WallKind::lifter ? 1 : 0;
                }
            }
        }
        CHECK(lifter_contacts > 1000);
        CHECK(balls_listed > 1000);
        // a few triangles per listed ball, not the lifter's whole mesh
        CHECK(listed_triangles < balls_listed * liner.facets_per_lifter() / 4);
    }
}

TEST_CASE("a ball on a wave lifter has one top contact whose key stays as it slides",
          "[liner][mill][history]") {
    // Lethabo's double-wave lifter (thesis Table I.1, 43 nodes 1 cm apart, folds up to 14.8 deg:
    // one smooth top at the default smooth fold of 30 deg). A 50 mm ball pressed 0.1 mm into the
    // top is moved over it from the leading to the trailing edge: it has one contact with the
    // top wherever it is (the old rule gave two at every concave fold: the trough between the
    // waves, the foot of each wave), on the facet holding the nearest point, and the contact's
    // key (history slot) stays the same from edge to edge.
    MillConfig cfg;
    cfg.radius = 4.267 / 2;
    cfg.length = 0.05;
    cfg.n_lifters = 30;
    GridOptions opt;
    opt.resample = Resample::keep;
    const MillLiner m(cfg, make_grid(read_profile_csv(mesh_dir + "lethabo/unworn.csv"), 0.05, opt));
    const Real R = cfg.radius, r = 0.025, phi = 0.7;
    const auto& ref = m.reference_lifter();
    int top_slot = -1, positions = 0, flank_too = 0;
    for (Real s = 0.03; s <= 0.392; s += 0.0005) {
        // the ball's centre on the radial line at s of lifter 2, 0.1 mm inside the lifter
        const Real th = m.leading_edge_angle(2, phi) - s / R;
        const Vec3 e(-std::sin(th), std::cos(th), 0);
        Real lo = R - 0.1, hi = R - 0.001; // the centre's radius: bisection on the overlap
        for (int it = 0; it < 60; ++it) {
            const Real mid = 0.5 * (lo + hi);
            Real deepest = 0;
            for (const auto& c : lookup(m, mid * e + Vec3(0, 0, 0.025), r, phi, 1.0, true))
                deepest = std::max(deepest, c.overlap);
            (deepest < 1e-4 ? lo : hi) = mid;
        }
        const auto got = lookup(m, hi * e + Vec3(0, 0, 0.025), r, phi, 1.0, true);
        CAPTURE(s, got.size());
        int on_top = 0;
        for (const auto& c : got) {
            const int local = c.facet - 2 * m.facets_per_lifter();
            REQUIRE(local >= 0);
            REQUIRE(local < m.facets_per_lifter());
            if (m.facet(c.facet).i >= 0 && m.facet(c.facet).i < m.grid().n()) {
                ++on_top;
                if (top_slot < 0) top_slot = c.slot;
                CHECK(c.slot == top_slot);
                CHECK(c.overlap == Approx(1e-4).margin(1e-9));
            } else {
                ++flank_too;
                CHECK(ref.surface(local) != ref.surface(0));
            }
        }
        CHECK(on_top == 1);
        ++positions;
    }
    CHECK(positions > 700);
    CHECK(top_slot == 3 + 4 * (2 * m.facets_per_lifter() + ref.surface(0)));
}

namespace {

/// Moys mill (as moys()) with lifters of two kinds: kind 0 the 22 mm square, kind 1 the same
/// square raised by `dh`; lifter k is of kind pattern[k mod len].
MillLiner moys_mixed(Real dh, std::vector<int> pattern) {
    MillConfig cfg = moys().config();
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 2;
    const Profile sq = read_profile_csv(mesh_dir + "moys/square22.csv");
    std::vector<LifterGrid> kinds;
    kinds.push_back(make_grid(sq, 0.023, opt));
    kinds.push_back(make_grid(raise_profile(sq, dh), 0.023, opt));
    return MillLiner(cfg, std::move(kinds), std::move(pattern));
}

/// The point at mill angle th, radius rho, axial z.
Vec3 at_angle(Real th, Real rho, Real z) {
    return {-rho * std::sin(th), rho * std::cos(th), z};
}

} // namespace

TEST_CASE("mixed lifters: a ball resting on lifter k touches the surface of kind(k)",
          "[liner][mill][kinds]") {
    const Real dh = 0.001; // the ball's centre stays in front of the raised top
    const MillLiner m = moys_mixed(dh, {0, 1});
    REQUIRE(m.n_kinds() == 2);
    CHECK(m.h_max() == Approx(0.022 + dh));
    CHECK(m.lifters_of_kind(1) == std::vector<int>{1, 3, 5, 7, 9, 11});
    const LifterGrid& g0 = m.grid(0);
    const LifterGrid& g1 = m.grid(1);
    REQUIRE(g1.n() == g0.n());
    REQUIRE(g1.m() == g0.m());
    const Real R = m.radius();
    // top cell i = n/2: its chord between nodes i and i + 1 of kind 0 (a flat top: both nodes
    // at h = 22 mm, the same s in both kinds)
    const int i = g0.n() / 2;
    const Real sa = g0.s[g0.index(i, 0)], sb = g0.s[g0.index(i + 1, 0)];
    const Real h = g0.h[g0.index(i, 0)];
    REQUIRE(g0.h[g0.index(i + 1, 0)] == Approx(h).margin(1e-15));
    REQUIRE(g1.s[g1.index(i, 0)] == Approx(sa).margin(1e-15));
    REQUIRE(g1.h[g1.index(i, 0)] == Approx(h + dh).margin(1e-15));
    const Real half = 0.5 * (sb - sa) / R; // half the angle the cell subtends
    const Real r = 0.004, delta = 2e-4;
    for (const Real phi : {0.0, 0.9, -4.2}) {
        for (int k = 0; k < m.n_lifters(); ++k) {
            // on the bisector of the chord, r - delta from kind 0's chord plane, mid z
            const Real th = m.leading_edge_angle(k, phi) - 0.5 * (sa + sb) / R;
            const Real rho = (R - h) * std::cos(half) - (r - delta);
            const Vec3 c = at_angle(th, rho, 0.5 * m.length());
            const auto found = lookup(m, c, r, phi, 0.0, true);
            CAPTURE(phi, k, m.kind_of(k));
            REQUIRE(found.size() == 1);
            CHECK(m.lifter_of(found[0].facet) == k);
            // the raised chord is parallel to kind 0's, dh cos(half) nearer the axis
            const Real expect = m.kind_of(k) == 0 ? delta : delta + dh * std::cos(half);
            CHECK(found[0].overlap == Approx(expect).margin(1e-12));
            CHECK(m.facet(found[0].facet).i == i);
        }
    }
}

TEST_CASE("mixed lifters: the lookup equals brute force; equal kinds are one kind bit for bit",
          "[liner][mill][kinds]") {
    int hits = 0;
    compare_lookup_with_brute_force(moys_mixed(0.004, {0, 1, 1}), 21, 8, 400, hits);
    CHECK(hits > 500);
    // two kinds with the same grid give the one-kind mill's contacts exactly
    const MillLiner one = moys();
    const MillLiner two = moys_mixed(0.0, {1, 0});
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<Real> unit(0, 1);
    int compared = 0;
    for (int q = 0; q < 4000; ++q) {
        const Real phi = 2 * mw::pi * unit(rng), r = 0.002 + 0.02 * unit(rng);
        const Real rho = one.radius() - 0.022 - r + (0.022 + 0.7 * r) * unit(rng);
        const Vec3 c = at_angle(2 * mw::pi * unit(rng), rho, one.length() * unit(rng));
        const auto a = lookup(one, c, r, phi, 2.0, false);
        const auto b = lookup(two, c, r, phi, 2.0, false);
        REQUIRE(a.size() == b.size());
        for (std::size_t k = 0; k < a.size(); ++k) {
            CHECK(a[k].slot == b[k].slot);
            CHECK(a[k].facet == b[k].facet);
            CHECK(a[k].point == b[k].point);
            CHECK(a[k].overlap == b[k].overlap);
        }
        compared += static_cast<int>(a.size());
    }
    CHECK(compared > 500);
}

TEST_CASE("mixed lifters: set_heights of one kind leaves the others", "[liner][mill][kinds]") {
    MillLiner m = moys_mixed(0.004, {0, 1});
    const std::vector<Real> h0 = m.grid(0).h;
    std::vector<Real> worn = m.grid(1).h;
    for (Real& x : worn) x -= 0.001;
    const auto rev = m.revision();
    m.set_heights(1, worn);
    CHECK(m.revision() != rev);
    CHECK(m.grid(0).h == h0);
    CHECK(m.grid(1).h == worn);
    CHECK(m.h_max() == Approx(0.025));
    const auto v = m.reference_lifter(1).vertex(static_cast<int>(m.grid(1).index(3, 0)));
    CHECK(std::hypot(v.x(), v.y()) == Approx(m.radius() - worn[m.grid(1).index(3, 0)]));
    CHECK_THROWS_AS(m.set_heights(2, worn), std::invalid_argument);
}

TEST_CASE("mixed lifters: kinds of other grid dimensions and bad patterns are refused",
          "[liner][mill][kinds]") {
    MillConfig cfg = moys().config();
    cfg.source = "case.toml";
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 2;
    const Profile sq = read_profile_csv(mesh_dir + "moys/square22.csv");
    auto refused = [&](std::vector<LifterGrid> kinds, std::vector<int> pattern,
                       const std::string& key, const std::string& needle) {
        try {
            MillLiner(cfg, std::move(kinds), std::move(pattern));
            FAIL("no InputError");
        } catch (const mw::InputError& e) {
            INFO(e.what());
            CHECK(e.file() == "case.toml");
            CHECK(std::string(e.what()).find(key) != std::string::npos);
            CHECK(std::string(e.what()).find(needle) != std::string::npos);
        }
    };
    GridOptions other = opt;
    other.segments = 12;
    refused({make_grid(sq, 0.023, opt), make_grid(sq, 0.023, other)}, {0, 1}, "lifters.kinds.1",
            "(n, m)");
    other = opt;
    other.axial_segments = 3;
    refused({make_grid(sq, 0.023, opt), make_grid(sq, 0.023, other)}, {0, 1}, "lifters.kinds.1",
            "(n, m)");
    refused({make_grid(sq, 0.023, opt), make_grid(sq, 0.023, opt)}, {0, 2}, "lifters.pattern.1",
            "[0, 1]");
    refused({make_grid(sq, 0.023, opt)}, {}, "lifters.pattern", "at least one");
}

TEST_CASE("mixed lifters: a kind without flanks gets zero-area flank facets",
          "[liner][mill][kinds]") {
    MillConfig cfg = moys().config();
    GridOptions opt;
    opt.segments = 19;
    opt.axial_segments = 2;
    // kind 1: a trapezoid whose end nodes are on the shell (no flanks of its own), as a lifter
    // worn down to the shell at its ends
    const Profile trap{{0.0, 0.005, 0.017, 0.022}, {0.0, 0.02, 0.02, 0.0}, "trap"};
    std::vector<LifterGrid> kinds;
    kinds.push_back(make_grid(read_profile_csv(mesh_dir + "moys/square22.csv"), 0.023, opt));
    kinds.push_back(make_grid(trap, 0.023, opt));
    const MillLiner m(cfg, std::move(kinds), {0, 1});
    const MillLiner square = moys();
    REQUIRE(m.facets_per_lifter() == square.facets_per_lifter());
    const int F = m.facets_per_lifter();
    int flank0 = 0, flank1 = 0;
    for (int f = 0; f < F; ++f) {
        const auto a = m.facet(f), b = m.facet(F + f); // lifter 0 (kind 0), lifter 1 (kind 1)
        CHECK(a.i == b.i);
        CHECK(a.j == b.j);
        if (a.i < 0 || a.i >= m.grid().n()) {
            CHECK(a.area > 0);
            CHECK(b.area == 0);
            ++flank0;
            ++flank1;
        }
    }
    CHECK(flank0 == 8); // 2 flanks x 2 axial cells x 2 triangles
    // the trapezoid's top: a ball above node 8's cell touches lifter 1 only
    const LifterGrid& g1 = m.grid(1);
    const Real sa = g1.s[g1.index(9, 0)], sb = g1.s[g1.index(10, 0)];
    const Real th = m.leading_edge_angle(1, 0.0) - 0.5 * (sa + sb) / m.radius();
    const Real rho = (m.radius() - 0.02) * std::cos(0.5 * (sb - sa) / m.radius()) - 0.0038;
    const auto found = lookup(m, at_angle(th, rho, 0.01), 0.004, 0.0, 0.0, true);
    REQUIRE(found.size() == 1);
    CHECK(m.lifter_of(found[0].facet) == 1);
    CHECK(found[0].overlap == Approx(0.0002).margin(1e-12));
}
