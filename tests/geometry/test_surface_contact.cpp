#include "millwear/geometry/surface_mesh.hpp"

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include <numeric>
#include <random>

using mw::Real;
using mw::Vec3;
using namespace mw::geometry;

namespace {

/// The unit square z = 0 triangulated irregularly: a jittered grid with random diagonals, and
/// some triangles split at a random interior point (vertices of valence 3 and high valence).
/// Vertices are then mapped by x -> Q x + T.
SurfaceMesh random_plane(std::mt19937_64& rng, int g, const Eigen::Matrix3d& Q, const Vec3& T) {
    std::uniform_real_distribution<Real> jitter(-0.3, 0.3), unit(0, 1);
    std::vector<Vec3> pts;
    for (int i = 0; i <= g; ++i) {
        for (int j = 0; j <= g; ++j) {
            Real x = Real(i) / g, y = Real(j) / g;
            if (i > 0 && i < g) x += jitter(rng) / g;
            if (j > 0 && j < g) y += jitter(rng) / g;
            pts.emplace_back(x, y, 0);
        }
    }
    auto id = [g](int i, int j) { return i * (g + 1) + j; };
    std::vector<Triangle> tris;
    for (int i = 0; i < g; ++i) {
        for (int j = 0; j < g; ++j) {
            const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
            if (unit(rng) < 0.5) {
                tris.push_back({a, b, c});
                tris.push_back({a, c, d});
            } else {
                tris.push_back({a, b, d});
                tris.push_back({b, c, d});
            }
        }
    }
    std::vector<Triangle> split;
    for (const auto& t : tris) {
        if (unit(rng) < 0.3) {
            Real x = unit(rng), y = unit(rng);
            if (x + y > 1) {
                x = 1 - x;
                y = 1 - y;
            }
            x = 0.1 + 0.8 * x;
            y = 0.1 + 0.8 * y * (1 - 0.1 / 0.9);
            const Vec3 p = pts[t[0]] + x * (pts[t[1]] - pts[t[0]]) + y * (pts[t[2]] - pts[t[0]]);
            if ((1 - x - y) > 0.05) {
                pts.push_back(p);
                const int m = static_cast<int>(pts.size()) - 1;
                split.push_back({t[0], t[1], m});
                split.push_back({t[1], t[2], m});
                split.push_back({t[2], t[0], m});
                continue;
            }
        }
        split.push_back(t);
    }
    std::vector<Real> v;
    for (const Vec3& p : pts) {
        const Vec3 q = Q * p + T;
        v.insert(v.end(), {q.x(), q.y(), q.z()});
    }
    return SurfaceMesh(std::move(v), std::move(split));
}

std::vector<int> all_triangles(const SurfaceMesh& m) {
    std::vector<int> c(static_cast<std::size_t>(m.n_triangles()));
    std::iota(c.begin(), c.end(), 0);
    return c;
}

} // namespace

TEST_CASE("SurfaceMesh adjacency and patches", "[geometry][mesh]") {
    // Two squares (2 triangles each), one sharing nothing with the other.
    std::vector<Real> v = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 0, 0, 6, 0, 0, 6, 1, 0, 5, 1, 0};
    SurfaceMesh m(v, {{0, 1, 2}, {0, 2, 3}, {4, 5, 6}, {4, 6, 7}});
    CHECK(m.n_vertices() == 8);
    CHECK(m.n_triangles() == 4);
    CHECK(m.n_edges() == 10);
    CHECK(m.n_patches() == 2);
    CHECK(m.patch(0) == 0);
    CHECK(m.patch(3) == 1);
    CHECK(m.n_boundary_edges() == 8);
    const int diag = m.triangle_edge(0, 2); // edge 2 of triangle 0: vertex 2 -> vertex 0
    CHECK(m.edge_triangles(diag).size() == 2);
    CHECK(m.vertex_triangles(0).size() == 2);
    CHECK(m.vertex_triangles(1).size() == 1);
    CHECK(m.normal(0).isApprox(Vec3(0, 0, 1)));
    CHECK(m.area(1) == Approx(0.5));
    CHECK_THROWS_AS(SurfaceMesh(v, {{0, 1, 9}}), std::invalid_argument);
    CHECK_THROWS_AS(SurfaceMesh(v, {{0, 1, 1}}), std::invalid_argument);
}

TEST_CASE("sphere on a randomly triangulated plane feels exactly the analytic plane",
          "[geometry][contact]") {
    std::mt19937_64 rng(2024);
    std::uniform_real_distribution<Real> unit(0, 1);
    const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
    const Vec3 T(0.3, -1.2, 2.5);
    const SurfaceMesh mesh = random_plane(rng, 10, Q, T);
    REQUIRE(mesh.n_patches() == 1);
    REQUIRE(mesh.n_triangles() > 230);
    const std::vector<int> cand = all_triangles(mesh);
    const Vec3 n_plane = Q * Vec3(0, 0, 1);
    std::array<SurfaceContact, max_contacts_per_patch> out;
    int n_checked = 0, on_vertex = 0, on_edge = 0;
    auto check_at = [&](Real x, Real y, Real side, Real r, Real d) {
        const Vec3 foot = Q * Vec3(x, y, 0) + T;
        const Vec3 c = foot + side * d * n_plane;
        const int n = surface_contacts(mesh, cand, c, r, out);
        CAPTURE(x, y, side, r, d);
        REQUIRE(n == 1);
        CHECK((out[0].point - foot).norm() <= 1e-10);
        CHECK((out[0].normal + side * n_plane).norm() <= 1e-10);
        CHECK(std::abs(out[0].overlap - (r - d)) <= 1e-10 * r);
        on_vertex += is_vertex(out[0].feature);
        on_edge += is_edge(out[0].feature);
        ++n_checked;
    };
    // Random centres, both sides, radii spanning several triangles.
    for (int q = 0; q < 4000; ++q) {
        const Real r = 0.02 + 0.2 * unit(rng);
        check_at(0.25 + 0.5 * unit(rng), 0.25 + 0.5 * unit(rng), unit(rng) < 0.5 ? 1 : -1, r,
                 r * (0.02 + 0.96 * unit(rng)));
    }
    // Exactly above interior vertices and edge midpoints (in the plane's own coordinates).
    for (int vtx = 0; vtx < mesh.n_vertices(); ++vtx) {
        const Vec3 local = Q.transpose() * (Vec3(mesh.vertex(vtx)) - T);
        if (local.x() < 0.25 || local.x() > 0.75 || local.y() < 0.25 || local.y() > 0.75) continue;
        check_at(local.x(), local.y(), 1, 0.1, 0.03);
    }
    for (int e = 0; e < mesh.n_edges(); ++e) {
        const auto ev = mesh.edge_vertices(e);
        const Vec3 mid = 0.5 * (Vec3(mesh.vertex(ev[0])) + Vec3(mesh.vertex(ev[1])));
        const Vec3 local = Q.transpose() * (mid - T);
        if (local.x() < 0.25 || local.x() > 0.75 || local.y() < 0.25 || local.y() > 0.75) continue;
        check_at(local.x(), local.y(), -1, 0.05, 0.049);
    }
    // Sliding: a ball rolled across the plane along a line at a fixed height, tiny steps.
    for (int step = 0; step <= 5000; ++step) {
        const Real t = step / 5000.0;
        check_at(0.25 + 0.5 * t, 0.3 + 0.37 * t, 1, 0.04, 0.035);
    }
    // Grazing: a centre a hair inside the radius of the plane still touches it (surface_contacts'
    // plane pre-test must not drop it), one a hair outside does not.
    for (int q = 0; q < 500; ++q)
        check_at(0.25 + 0.5 * unit(rng), 0.25 + 0.5 * unit(rng), q % 2 == 0 ? 1 : -1, 0.05,
                 0.05 * (1 - 1e-10));
    CHECK(surface_contacts(mesh, cand, T + Q * Vec3(0.5, 0.5, 0.05 * (1 + 1e-7)), 0.05, out) == 0);
    CHECK(n_checked > 9000);
    CHECK(on_vertex > 10); // the rule was exercised on vertices and edges, not only faces
    CHECK(on_edge > 10);
    // No contact beyond the radius; candidates may repeat.
    std::vector<int> twice = cand;
    twice.insert(twice.end(), cand.begin(), cand.end());
    CHECK(surface_contacts(mesh, twice, T + Q * Vec3(0.5, 0.5, 0.2), 0.19, out) == 0);
    CHECK(surface_contacts(mesh, twice, T + Q * Vec3(0.5, 0.5, 0.1), 0.15, out) == 1);
}

TEST_CASE("concave fold gives two face contacts, convex ridge one", "[geometry][contact]") {
    // Floor z = 0 for x in [-1, 0] and a wall rising at 60 degrees for x in [0, 1], each side
    // split into four triangles along the fold line x = 0 (y in [0, 2]).
    const Real a = mw::pi / 3;
    std::vector<Real> v = {-1,          0,           0,           -1,          1,
                           0,           -1,          2,           0, // 0 1 2
                           0,           0,           0,           0,           1,
                           0,           0,           2,           0, // 3 4 5 fold
                           std::cos(a), 0,           std::sin(a), std::cos(a), 1,
                           std::sin(a), std::cos(a), 2,           std::sin(a)}; // 6 7 8
    std::vector<Triangle> t = {{0, 3, 1}, {1, 3, 4}, {1, 4, 2}, {2, 4, 5},
                               {3, 6, 4}, {4, 6, 7}, {4, 7, 5}, {5, 7, 8}};
    const SurfaceMesh valley(v, t);
    std::array<SurfaceContact, max_contacts_per_patch> out;
    const std::vector<int> cand = all_triangles(valley);
    // Ball of radius 0.3 in the valley, centre at height 0.2 above the floor, 0.25 from the wall.
    const Vec3 n_wall(-std::sin(a), 0, std::cos(a)); // wall normal toward the valley
    const Vec3 on_wall = Vec3(0.5 * std::cos(a), 0.9, 0.5 * std::sin(a));
    // centre c with c.z = 0.2 and distance 0.25 to the wall plane through the origin.
    // c = (x, 0.9, 0.2): n_wall.c = -x sin a + 0.2 cos a = 0.25
    const Real x = (0.2 * std::cos(a) - 0.25) / std::sin(a);
    const Vec3 c(x, 0.9, 0.2);
    REQUIRE(std::abs(n_wall.dot(c) - 0.25) < 1e-14);
    (void)on_wall;
    const int n = surface_contacts(valley, cand, c, 0.3, out);
    REQUIRE(n == 2);
    int floor_hits = 0, wall_hits = 0;
    for (int q = 0; q < n; ++q) {
        CHECK(out[q].feature == Feature::face);
        if (out[q].triangle < 4) {
            ++floor_hits;
            CHECK((out[q].point - Vec3(c.x(), c.y(), 0)).norm() < 1e-12);
            CHECK(out[q].overlap == Approx(0.1).epsilon(1e-12));
        } else {
            ++wall_hits;
            CHECK((out[q].point - (c - 0.25 * n_wall)).norm() < 1e-12);
            CHECK(out[q].overlap == Approx(0.05).epsilon(1e-12));
        }
    }
    CHECK(floor_hits == 1);
    CHECK(wall_hits == 1);
    CHECK(out[0].triangle < out[1].triangle); // deterministic order: by triangle id

    // The same surface seen from below is a convex ridge: one contact, on the fold edge.
    const Vec3 below(0.05, 0.7, -0.2);
    REQUIRE(surface_contacts(valley, cand, below, 0.3, out) == 1);
    CHECK(is_edge(out[0].feature));
    CHECK((out[0].point - Vec3(0, 0.7, 0)).norm() < 1e-12);
    // From below on an edge shared by 2 triangles at a fold vertex (y = 1): still one contact.
    const Vec3 at_vertex(0.0, 1.0, -0.1);
    REQUIRE(surface_contacts(valley, cand, at_vertex, 0.3, out) == 1);
    CHECK(out[0].overlap == Approx(0.2).epsilon(1e-12));
}

TEST_CASE("at most four contacts per patch, the deepest, ordered by triangle",
          "[geometry][contact]") {
    // A hexagonal pit: apex at the origin, rim at radius 1 and height 1.
    std::vector<Real> v = {0, 0, 0};
    for (int k = 0; k < 6; ++k) {
        v.insert(v.end(), {std::cos(k * mw::pi / 3), std::sin(k * mw::pi / 3), 1.0});
    }
    std::vector<Triangle> t;
    for (int k = 0; k < 6; ++k) t.push_back({0, 1 + k, 1 + (k + 1) % 6});
    const SurfaceMesh pit(v, t);
    const std::vector<int> cand = all_triangles(pit);
    std::array<SurfaceContact, max_contacts_per_patch> out;
    const Vec3 c(0.03, 0.01, 0.8); // touches all six faces, slightly off axis
    const Real r = 0.6;
    // Depth of each face: brute force over the faces.
    std::vector<std::pair<Real, int>> depth;
    for (int k = 0; k < 6; ++k) {
        const auto cp = closest_point_triangle(c, pit.vertex(t[k][0]), pit.vertex(t[k][1]),
                                               pit.vertex(t[k][2]));
        REQUIRE(cp.feature == Feature::face);
        depth.emplace_back((cp.point - c).norm(), k);
    }
    std::sort(depth.begin(), depth.end());
    REQUIRE(depth.back().first < r);
    const int n = surface_contacts(pit, cand, c, r, out);
    REQUIRE(n == 4);
    std::vector<int> expect;
    for (int q = 0; q < 4; ++q) expect.push_back(depth[q].second);
    std::sort(expect.begin(), expect.end());
    for (int q = 0; q < 4; ++q) CHECK(out[q].triangle == expect[q]);
}

namespace {

/// A fold along the y axis: two strips x in [-w, 0] and [0, w] (y in [0, 2], four triangles
/// each along y), each rising from the fold line at `slope_deg` (a valley seen from +z: the
/// interior angle is 180 - 2 slope_deg). Triangles 0..3 left, 4..7 right, normals up.
SurfaceMesh fold(Real slope_deg, Real w = 1) {
    const Real a = slope_deg * mw::pi / 180, c = std::cos(a) * w, s = std::sin(a) * w;
    const std::vector<Real> v = {-c, 0, s, -c, 1, s, -c, 2, s,  // 0 1 2 left rim
                                 0,  0, 0, 0,  1, 0, 0,  2, 0,  // 3 4 5 fold
                                 c,  0, s, c,  1, s, c,  2, s}; // 6 7 8 right rim
    return SurfaceMesh(v, {{0, 3, 1},
                           {1, 3, 4},
                           {1, 4, 2},
                           {2, 4, 5}, //
                           {3, 6, 4},
                           {4, 6, 7},
                           {4, 7, 5},
                           {5, 7, 8}});
}

} // namespace

TEST_CASE("smooth edges and smooth surfaces of a mesh", "[geometry][mesh]") {
    // a 4 deg fold (176 deg valley): one smooth surface at the default 30 deg
    const SurfaceMesh shallow = fold(2);
    CHECK(shallow.smooth_fold() == Approx(default_smooth_fold_deg * mw::pi / 180));
    CHECK(shallow.n_surfaces() == 1);
    for (int t = 0; t < 8; ++t) CHECK(shallow.surface(t) == 0);
    // a 60 deg fold (120 deg groove): two, each named by its lowest triangle
    const SurfaceMesh groove = fold(30);
    CHECK(groove.n_surfaces() == 2);
    for (int t = 0; t < 8; ++t) CHECK(groove.surface(t) == (t < 4 ? 0 : 4));
    // the tolerance decides: 4 deg is sharp below a 3 deg smooth fold, 60 deg smooth below 61 deg
    const Real deg = mw::pi / 180;
    CHECK(SurfaceMesh(shallow.vertices(), shallow.triangles(), 3 * deg).n_surfaces() == 2);
    CHECK(SurfaceMesh(groove.vertices(), groove.triangles(), 61 * deg).n_surfaces() == 1);
    // a flat mesh is one smooth surface even at a smooth fold of 0
    CHECK(SurfaceMesh(fold(0).vertices(), fold(0).triangles(), 0).n_surfaces() == 1);
    // orientation does not matter: a triangle flipped across a flat edge is still smooth
    std::vector<Triangle> flipped = fold(0).triangles();
    std::swap(flipped[5][1], flipped[5][2]);
    CHECK(SurfaceMesh(fold(0).vertices(), flipped, 0).n_surfaces() == 1);
    CHECK_THROWS_AS(SurfaceMesh(shallow.vertices(), shallow.triangles(), 90 * deg),
                    std::invalid_argument);
    CHECK_THROWS_AS(SurfaceMesh(shallow.vertices(), shallow.triangles(), -1e-3),
                    std::invalid_argument);
}

TEST_CASE("a shallow fold is one contact, the nearest point's; a sharp groove two",
          "[geometry][contact]") {
    std::array<SurfaceContact, max_contacts_per_patch> out;
    const Real r = 0.3;
    // 176 deg valley: a ball resting in it touches both sides, and has one contact, with the
    // normal and overlap of the nearest point
    {
        const SurfaceMesh m = fold(2);
        const std::vector<int> cand = all_triangles(m);
        const Real a = 2 * mw::pi / 180;
        for (const Real x : {-0.05, -0.01, -1e-4, 1e-4, 0.02, 0.07}) {
            const Vec3 c(x, 0.9, 0.29);
            const Vec3 nl(std::sin(a), 0, std::cos(a)), nr(-std::sin(a), 0, std::cos(a));
            const Real dl = nl.dot(c), dr = nr.dot(c); // distances to the two planes
            REQUIRE(dl < r);
            REQUIRE(dr < r);
            REQUIRE(surface_contacts(m, cand, c, r, out) == 1);
            CAPTURE(x);
            const bool left = dl < dr;
            CHECK(out[0].overlap == Approx(r - std::min(dl, dr)).epsilon(1e-12));
            CHECK((out[0].normal + (left ? nl : nr)).norm() < 1e-12);
            CHECK((out[0].triangle < 4) == left); // booked on the facet holding the point
            CHECK(out[0].feature == Feature::face);
            CHECK(out[0].key == 0);
        }
    }
    // 120 deg groove: two contacts, one per side, each the plane's; their keys differ
    {
        const SurfaceMesh m = fold(30);
        const std::vector<int> cand = all_triangles(m);
        const Real a = 30 * mw::pi / 180;
        const Vec3 c(0.01, 0.9, 0.33);
        const Vec3 nl(std::sin(a), 0, std::cos(a)), nr(-std::sin(a), 0, std::cos(a));
        REQUIRE(surface_contacts(m, cand, c, r, out) == 2);
        CHECK(out[0].triangle < 4);
        CHECK(out[1].triangle >= 4);
        CHECK(out[0].overlap == Approx(r - nl.dot(c)).epsilon(1e-12));
        CHECK(out[1].overlap == Approx(r - nr.dot(c)).epsilon(1e-12));
        CHECK(out[0].key == max_contacts_per_patch * 0);
        CHECK(out[1].key == max_contacts_per_patch * 4);
    }
}

TEST_CASE("a ball bridging a groove of shallow folds has a contact on each side",
          "[geometry][contact]") {
    // A groove across x made of 18 deg folds (one smooth surface at the default smooth fold):
    // flat, then 4 cm segments at -18, -36, -18, 0, 18, 36, 18 deg, then flat. A ball of radius
    // 0.3 over it touches both rims, the bottom out of its reach (0.3066 and more from its
    // centre): two pieces of one smooth surface, a contact at each, keys 4 s and 4 s + 1.
    std::vector<std::pair<Real, Real>> profile = {{-1.0, 0.0}, {-0.1, 0.0}};
    for (const Real deg : {-18.0, -36.0, -18.0, 0.0, 18.0, 36.0, 18.0}) {
        const auto [x, z] = profile.back();
        const Real a = deg * mw::pi / 180;
        profile.emplace_back(x + 0.04 * std::cos(a), z + 0.04 * std::sin(a));
    }
    profile.emplace_back(1.0, 0.0);
    std::vector<Real> v;
    for (const auto& [x, z] : profile) v.insert(v.end(), {x, 0.0, z, x, 1.0, z});
    std::vector<Triangle> t;
    for (int i = 0; i + 1 < static_cast<int>(profile.size()); ++i) {
        t.push_back({2 * i, 2 * i + 2, 2 * i + 1});
        t.push_back({2 * i + 2, 2 * i + 3, 2 * i + 1});
    }
    const SurfaceMesh m(v, t);
    REQUIRE(m.n_surfaces() == 1);
    const std::vector<int> cand = all_triangles(m);
    std::array<SurfaceContact, max_contacts_per_patch> out;
    const Real mid = 0.5 * (profile[1].first + profile[profile.size() - 2].first);
    const Vec3 c(mid + 0.001, 0.5, 0.265);
    REQUIRE(surface_contacts(m, cand, c, 0.3, out) == 2);
    CHECK(out[0].point.x() < mid - 0.05);
    CHECK(out[1].point.x() > mid + 0.05);
    CHECK(out[0].overlap == Approx(0.3 - 0.2920).margin(2e-4));
    CHECK(out[0].key == 0);
    CHECK(out[1].key == 1);
}
