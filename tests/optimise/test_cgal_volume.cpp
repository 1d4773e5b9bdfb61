// V' of the profile update (six signed tetrahedra per cell, Appendix C) against the volume
// between the two lifter meshes the DEM uses before and after the update (MillLiner's own
// triangles), measured by CGAL (geometry::closed_mesh_volume_cgal): no formula with V''s
// assumptions, only the meshes.
#include "millwear/geometry/mesh_check.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/optimise/objective.hpp"

#include <catch2/catch.hpp>

#include <array>
#include <map>
#include <random>
#include <set>

using namespace mw;

namespace {

/// A lifter with `n` cells around the profile and `m` along z on a mill of radius R: with
/// R = 1 km the shell is flat to 1e-5 over the lifter, so the mesh volume is the (s, h, z)
/// volume of V' up to that.
liner::MillLiner lifter(Real R, int n, int m, liner::Discretisation disc) {
    liner::MillConfig cfg;
    cfg.radius = R;
    cfg.length = 0.3;
    cfg.n_lifters = 1;
    liner::Profile p{{0, 0.02, 0.05, 0.07, 0.1}, {0.04, 0.05, 0.045, 0.06, 0.03}, "test"};
    liner::GridOptions opt;
    opt.segments = n;
    opt.resample = liner::Resample::uniform;
    opt.axial_segments = m;
    opt.discretisation = disc;
    opt.pivot_s = 0.06;
    opt.pivot_h = -0.2;
    return liner::MillLiner(cfg, liner::make_grid(p, cfg.length, opt));
}

/// Volume between the old and the new mesh over cell (i, j): the cell's two top facets of the
/// old mesh, those of the new one turned over, and a wall under each boundary edge of the cell,
/// as one closed mesh whose volume CGAL measures. Vertices are shifted by `origin` (a
/// translation, for rounding).
Real mesh_cell_volume(const geometry::SurfaceMesh& old_mesh, const geometry::SurfaceMesh& new_mesh,
                      int i, int j, int m, const Vec3& origin) {
    std::map<int, int> local; // mesh vertex -> 0..3
    std::vector<Real> v;
    std::vector<geometry::Triangle> t;
    std::vector<std::array<int, 3>> top;
    for (int f = 0; f < 2; ++f) {
        const auto& tri = old_mesh.triangle(2 * (i * m + j) + f);
        REQUIRE(tri == new_mesh.triangle(2 * (i * m + j) + f));
        std::array<int, 3> loc{};
        for (int k = 0; k < 3; ++k) {
            loc[k] = local.try_emplace(tri[k], static_cast<int>(local.size())).first->second;
        }
        top.push_back(loc);
    }
    REQUIRE(local.size() == 4);
    std::vector<int> by_local(4);
    for (const auto& [q, l] : local) by_local[static_cast<std::size_t>(l)] = q;
    for (const auto* mesh : {&old_mesh, &new_mesh})
        for (int l = 0; l < 4; ++l) {
            const Vec3 p = mesh->vertex(by_local[static_cast<std::size_t>(l)]) - origin;
            v.insert(v.end(), {p.x(), p.y(), p.z()});
        }
    auto O = [](int l) { return l; };
    auto N = [](int l) { return 4 + l; };
    std::set<std::pair<int, int>> edges; // directed boundary edges of the old facets
    for (const auto& tri : top) {
        t.push_back({O(tri[0]), O(tri[1]), O(tri[2])}); // faces the axis: out of the region
        t.push_back({N(tri[0]), N(tri[2]), N(tri[1])}); // turned over
        for (int k = 0; k < 3; ++k) {
            const int a = tri[k], b = tri[(k + 1) % 3];
            if (edges.erase({b, a}) == 0) edges.insert({a, b});
        }
    }
    REQUIRE(edges.size() == 4);
    for (const auto& [a, b] : edges) {
        t.push_back({O(b), O(a), N(a)});
        t.push_back({O(b), N(a), N(b)});
    }
    return geometry::closed_mesh_volume_cgal(v, t);
}

void compare(liner::Discretisation disc, unsigned seed) {
    const int n = 5, m = 3;
    liner::MillLiner before = lifter(1000.0, n, m, disc), after = before;
    const liner::LifterGrid& g = before.grid();
    std::mt19937 rng(seed);
    std::uniform_real_distribution<Real> u(0, 1);
    // Every node lower by 1-5 mm at random: the new corners of a cell are far from one plane,
    // so the two diagonals of a cell give V' that differ by tens of per cent.
    std::vector<Real> y(g.h.size());
    for (std::size_t q = 0; q < y.size(); ++q) y[q] = g.h[q] - 0.001 - 0.004 * u(rng);
    after.set_heights(y);
    optimise::Grid3D grid;
    grid.s_nodes = g.s_nodes;
    grid.z_nodes = g.z_nodes;
    grid.y = g.h;
    if (disc == liner::Discretisation::radial) {
        grid.disc = optimise::Discretisation::radial;
        grid.pivot_s = g.pivot_s;
        grid.pivot_h = g.pivot_h;
        grid.s = g.s;
    }
    const std::vector<Real> Vp = optimise::removed_volumes_3d(grid, y);
    const Vec3 origin = before.reference_lifter().vertex(0);
    Real sum_mesh = 0, sum_Vp = 0, worst = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            const Real mesh = mesh_cell_volume(before.reference_lifter(), after.reference_lifter(),
                                               i, j, m, origin);
            const Real vp = Vp[static_cast<std::size_t>(i * m + j)];
            sum_mesh += mesh;
            sum_Vp += vp;
            worst = std::max(worst, std::abs(vp - mesh) / mesh);
        }
    INFO("radial " << (disc == liner::Discretisation::radial) << ": largest |V' - mesh| / mesh "
                   << worst << ", sums " << sum_Vp << " and " << sum_mesh << " m^3");
    CHECK(sum_mesh > 0);
    CHECK(worst < 2e-4); // the shell's curvature over 10 cm at R = 1 km, and rounding
    CHECK(std::abs(sum_Vp - sum_mesh) < 1e-4 * sum_mesh);
}

} // namespace

TEST_CASE("V' of every cell is the volume between the lifter meshes before and after (CGAL)",
          "[optimise][cgal]") {
    for (unsigned seed : {1u, 2u, 3u}) {
        compare(liner::Discretisation::vertical, seed);
        compare(liner::Discretisation::radial, seed);
    }
}
