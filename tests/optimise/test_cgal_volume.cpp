// V' of a cell (six signed tetrahedra, Appendix C) against CGAL's volume of the same closed
// polyhedron. CGAL stays in this one test translation unit.
#include "millwear/optimise/objective.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Surface_mesh.h>
#include <catch2/catch.hpp>

#include <random>

using namespace mw;
using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<K::Point_3>;

namespace {

/// The closed polyhedron between the old and new surface of one cell: old top cut along the
/// diagonal 0-2, new bottom along the same diagonal, four vertical side faces (planar).
Real cgal_cell_volume(const std::array<Vec3, 4>& o, const std::array<Vec3, 4>& n) {
    Mesh m;
    Mesh::Vertex_index vo[4], vn[4];
    for (int c = 0; c < 4; ++c) {
        vo[c] = m.add_vertex(K::Point_3(o[c].x(), o[c].y(), o[c].z()));
        vn[c] = m.add_vertex(K::Point_3(n[c].x(), n[c].y(), n[c].z()));
    }
    // Outward orientation for old above new: the corner order 0,1,2,3 runs clockwise seen from +y
    // (s = x, z), so the top faces are (0,2,1), (0,3,2) and the bottom faces (0,1,2), (0,2,3).
    m.add_face(vo[0], vo[2], vo[1]);
    m.add_face(vo[0], vo[3], vo[2]);
    m.add_face(vn[0], vn[1], vn[2]);
    m.add_face(vn[0], vn[2], vn[3]);
    for (int c = 0; c < 4; ++c) {
        const int d = (c + 1) % 4;
        m.add_face(vo[c], vo[d], vn[d]);
        m.add_face(vo[c], vn[d], vn[c]);
    }
    REQUIRE(CGAL::is_closed(m));
    REQUIRE(CGAL::Polygon_mesh_processing::is_outward_oriented(m));
    return CGAL::Polygon_mesh_processing::volume(m);
}

} // namespace

TEST_CASE("cell volume equals CGAL's volume of the closed polyhedron", "[optimise][cgal]") {
    std::mt19937 rng(17);
    std::uniform_real_distribution<Real> u(0, 1);
    for (int k = 0; k < 200; ++k) {
        const Real s0 = u(rng), z0 = u(rng), dx = 0.01 + 0.05 * u(rng), dz = 0.01 + 0.2 * u(rng);
        const Real S[4] = {s0, s0 + dx, s0 + dx, s0};
        const Real Z[4] = {z0, z0, z0 + dz, z0 + dz};
        std::array<Vec3, 4> o, n;
        for (int c = 0; c < 4; ++c) {
            const Real y = 0.03 + 0.02 * u(rng);
            o[c] = Vec3(S[c], y, Z[c]);
            n[c] = Vec3(S[c], y - 0.001 - 0.01 * u(rng), Z[c]); // new surface below the old
        }
        const Real mine = optimise::cell_volume_3d(o, n);
        const Real cgal = cgal_cell_volume(o, n);
        INFO("cell " << k);
        CHECK(mine > 0);
        CHECK(std::abs(mine - cgal) <= 1e-10 * cgal); // relative, volumes are ~1e-6 m^3
    }
}
