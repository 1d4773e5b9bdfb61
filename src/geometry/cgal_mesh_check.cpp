// The only translation unit of the geometry module that includes CGAL (compile time).
#include "millwear/geometry/mesh_check.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <fmt/format.h>

#include <map>
#include <stdexcept>
#include <utility>
#include <vector>

namespace mw::geometry {

namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using CgalMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

void to_soup(std::span<const Real> v, std::span<const Triangle> t, std::vector<Point>& points,
             std::vector<std::vector<std::size_t>>& polygons) {
    points.clear();
    polygons.clear();
    for (std::size_t q = 0; q + 2 < v.size(); q += 3) points.emplace_back(v[q], v[q + 1], v[q + 2]);
    for (const auto& tri : t) {
        polygons.push_back({static_cast<std::size_t>(tri[0]), static_cast<std::size_t>(tri[1]),
                            static_cast<std::size_t>(tri[2])});
    }
}

} // namespace

std::string MeshCheck::describe() const {
    if (valid()) return fmt::format("valid ({} facets)", n_triangles);
    std::string s;
    auto add = [&](int n, const char* what) {
        if (n == 0) return;
        if (!s.empty()) s += ", ";
        s += fmt::format("{} {}", n, what);
    };
    add(n_degenerate, "degenerate facet(s)");
    add(n_non_manifold_edges, "non-manifold edge(s)");
    add(n_inconsistent_edges, "inconsistently oriented edge(s) (inverted facets)");
    add(n_self_intersections, "self-intersecting facet pair(s)");
    if (inside_out) {
        if (!s.empty()) s += ", ";
        s += fmt::format("closed mesh is inside out (volume {:.6g} m^3 < 0)", signed_volume);
    }
    return fmt::format("invalid mesh ({} facets): {}", n_triangles, s);
}

MeshCheck check_mesh_cgal(std::span<const Real> vertices, std::span<const Triangle> triangles) {
    MeshCheck r;
    r.n_triangles = static_cast<int>(triangles.size());
    std::vector<Point> points;
    std::vector<std::vector<std::size_t>> polygons;
    to_soup(vertices, triangles, points, polygons);
    // Degenerate facets: exact collinearity or a tiny area relative to the longest edge.
    for (const auto& tri : triangles) {
        const Point &a = points[tri[0]], &b = points[tri[1]], &c = points[tri[2]];
        const double area2 =
            std::sqrt(CGAL::to_double(CGAL::cross_product(b - a, c - a).squared_length()));
        const double e2 = std::max({CGAL::to_double(CGAL::squared_distance(a, b)),
                                    CGAL::to_double(CGAL::squared_distance(b, c)),
                                    CGAL::to_double(CGAL::squared_distance(a, c))});
        if (CGAL::collinear(a, b, c) || area2 <= 1e-14 * e2) ++r.n_degenerate;
    }
    // Edge use: directed counts per undirected edge.
    std::map<std::pair<int, int>, std::pair<int, int>> use; // (min,max) -> (forward, backward)
    for (const auto& tri : triangles) {
        for (int k = 0; k < 3; ++k) {
            const int a = tri[k], b = tri[(k + 1) % 3];
            auto& u = use[{std::min(a, b), std::max(a, b)}];
            (a < b ? u.first : u.second) += 1;
        }
    }
    bool all_two = true;
    for (const auto& [edge, u] : use) {
        const int total = u.first + u.second;
        if (total > 2) ++r.n_non_manifold_edges;
        if (total == 2 && u.first != 1) ++r.n_inconsistent_edges;
        all_two = all_two && total == 2;
    }
    r.closed = all_two && !triangles.empty();
    // Self-intersections on an oriented copy (orientation was checked above).
    if (r.n_degenerate == 0 && !triangles.empty()) {
        std::vector<Point> pts = points;
        std::vector<std::vector<std::size_t>> polys = polygons;
        PMP::orient_polygon_soup(pts, polys);
        CgalMesh mesh;
        PMP::polygon_soup_to_polygon_mesh(pts, polys, mesh);
        std::vector<std::pair<CgalMesh::Face_index, CgalMesh::Face_index>> pairs;
        PMP::self_intersections(mesh, std::back_inserter(pairs));
        r.n_self_intersections = static_cast<int>(pairs.size());
        if (r.closed && r.n_inconsistent_edges == 0 && r.n_non_manifold_edges == 0 &&
            r.n_self_intersections == 0) {
            r.signed_volume = closed_mesh_volume_cgal(vertices, triangles);
            r.inside_out = r.signed_volume < 0;
        }
    }
    return r;
}

double closed_mesh_volume_cgal(std::span<const Real> vertices,
                               std::span<const Triangle> triangles) {
    std::vector<Point> points;
    std::vector<std::vector<std::size_t>> polygons;
    to_soup(vertices, triangles, points, polygons);
    if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
        throw std::invalid_argument(
            "closed_mesh_volume_cgal: facets do not form a consistently oriented 2-manifold");
    }
    CgalMesh mesh;
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
    if (!CGAL::is_closed(mesh)) {
        throw std::invalid_argument("closed_mesh_volume_cgal: the mesh has boundary edges");
    }
    return CGAL::to_double(PMP::volume(mesh));
}

} // namespace mw::geometry
