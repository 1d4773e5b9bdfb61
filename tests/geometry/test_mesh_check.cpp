#include "millwear/geometry/mesh_check.hpp"

#include <catch2/catch.hpp>

#include "mesh_fixtures.hpp"
#include <stdexcept>

using mw::Real;
using namespace mw::geometry;

TEST_CASE("CGAL check accepts a valid closed box and measures its volume", "[geometry][cgal]") {
    const SurfaceMesh box = mw::test::box_mesh(0, 2, 0, 3, -1, 0.5);
    const MeshCheck c = check_mesh_cgal(box);
    INFO(c.describe());
    CHECK(c.valid());
    CHECK(c.closed);
    CHECK(c.signed_volume == Approx(9.0).epsilon(1e-14));
    CHECK(closed_mesh_volume_cgal(box.vertices(), box.triangles()) == Approx(9.0).epsilon(1e-14));
    // An open mesh (box without its last facet) has no volume.
    std::vector<Triangle> open(box.triangles().begin(), box.triangles().end() - 1);
    CHECK_THROWS_AS(closed_mesh_volume_cgal(box.vertices(), open), std::invalid_argument);
    const MeshCheck oc = check_mesh_cgal(box.vertices(), open);
    CHECK(oc.valid());
    CHECK(!oc.closed);
}

TEST_CASE("CGAL check catches inverted, inside-out, degenerate and self-intersecting meshes",
          "[geometry][cgal]") {
    const SurfaceMesh box = mw::test::box_mesh(0, 1, 0, 1, 0, 1);
    // One facet flipped.
    std::vector<Triangle> flipped = box.triangles();
    std::swap(flipped[3][1], flipped[3][2]);
    const MeshCheck f = check_mesh_cgal(box.vertices(), flipped);
    CHECK(!f.valid());
    CHECK(f.n_inconsistent_edges == 3);
    CHECK(f.describe().find("inverted") != std::string::npos);
    // All facets flipped: consistent, but inside out.
    std::vector<Triangle> inside_out = box.triangles();
    for (auto& t : inside_out) std::swap(t[1], t[2]);
    const MeshCheck io = check_mesh_cgal(box.vertices(), inside_out);
    CHECK(io.n_inconsistent_edges == 0);
    CHECK(io.inside_out);
    CHECK(!io.valid());
    CHECK(closed_mesh_volume_cgal(box.vertices(), inside_out) == Approx(-1.0));
    // Degenerate facet.
    const std::vector<Real> dv = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 1, 0};
    const MeshCheck d = check_mesh_cgal(dv, std::vector<Triangle>{{0, 1, 2}, {0, 1, 3}});
    CHECK(d.n_degenerate == 1);
    CHECK(!d.valid());
    // Two triangles piercing each other.
    const std::vector<Real> xv = {0,   0,   0,  2,   0,   0, 0,   2,   0,
                                  0.5, 0.5, -1, 0.5, 0.5, 1, 1.5, 0.5, 0};
    const MeshCheck x = check_mesh_cgal(xv, std::vector<Triangle>{{0, 1, 2}, {3, 4, 5}});
    CHECK(x.n_self_intersections == 1);
    CHECK(!x.valid());
    // A folded strip whose far end passes through its start (self-intersecting, manifold).
    const std::vector<Real> sv = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0.5, 0.5, -1, 0.5, 0.5, 1};
    const MeshCheck s = check_mesh_cgal(sv, std::vector<Triangle>{{0, 1, 2}, {1, 3, 2}, {3, 4, 5}});
    CHECK(s.n_self_intersections >= 1);
    CHECK(!s.valid());
}
