#pragma once
/// \file
/// Validity checks of triangle meshes. The implementation uses CGAL (src/geometry/cgal_*.cpp);
/// this header is CGAL-free.
#include "millwear/core/types.hpp"
#include "millwear/geometry/surface_mesh.hpp"

#include <span>
#include <string>

namespace mw::geometry {

/// Result of check_mesh_cgal().
struct MeshCheck {
    int n_triangles = 0;
    int n_degenerate = 0;         ///< facets with collinear vertices (exact predicate) or area
                                  ///< below 1e-14 of their longest edge squared
    int n_non_manifold_edges = 0; ///< edges shared by more than two facets
    int n_inconsistent_edges = 0; ///< edges run in the same direction by both of their facets
                                  ///< (a flipped / inverted facet)
    int n_self_intersections = 0; ///< pairs of facets that intersect other than in a shared
                                  ///< edge or vertex
    bool closed = false;          ///< every edge has exactly two facets
    Real signed_volume = 0;       ///< closed meshes: > 0 when the normals point outwards [m^3]
    bool inside_out = false;      ///< closed, consistently oriented and signed_volume < 0
    bool valid() const noexcept {
        return n_degenerate == 0 && n_non_manifold_edges == 0 && n_inconsistent_edges == 0 &&
               n_self_intersections == 0 && !inside_out;
    }
    /// One line: "valid" or the list of problems.
    std::string describe() const;
};

/// Checks: degenerate facets, non-manifold edges, consistent orientation, self-intersections
/// (CGAL Polygon_mesh_processing::self_intersections, exact predicates) and, for a closed mesh,
/// that the normals face outwards (positive volume): the side a charge on the outside sees.
MeshCheck check_mesh_cgal(std::span<const Real> vertices, std::span<const Triangle> triangles);
inline MeshCheck check_mesh_cgal(const SurfaceMesh& mesh) {
    return check_mesh_cgal(mesh.vertices(), mesh.triangles());
}

/// Signed volume [m^3] enclosed by a closed, consistently oriented triangle mesh (CGAL
/// Polygon_mesh_processing::volume); positive when the normals point outwards. Throws
/// std::invalid_argument if the mesh is not a closed 2-manifold.
double closed_mesh_volume_cgal(std::span<const Real> vertices, std::span<const Triangle> triangles);

} // namespace mw::geometry
