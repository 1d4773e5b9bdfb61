#pragma once
/// \file
/// Triangulated surfaces: vertices as interleaved doubles, triangles, edge and vertex adjacency,
/// connected patches, and the sphere-surface contact rule (docs/geometry.md §2).
#include "millwear/core/types.hpp"
#include "millwear/geometry/triangle.hpp"

#include <array>
#include <span>
#include <vector>

namespace mw::geometry {

using Triangle = std::array<int, 3>;

/// Axis-aligned box.
struct Box {
    Vec3 lo = Vec3::Constant(1e300);
    Vec3 hi = Vec3::Constant(-1e300);
    void add(const Vec3& p) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
    }
    /// True when the sphere (c, r) can touch the box.
    bool touches(const Vec3& c, Real r) const {
        return (c.array() >= lo.array() - r).all() && (c.array() <= hi.array() + r).all();
    }
};

/// Default of the largest fold between two facets that share an edge (the angle between their
/// normals) up to which they belong to one smooth surface [deg] (case key
/// `contact.smooth_fold_deg`, docs/geometry.md §2): about twice the steepest fold of the
/// digitised wave and worn profiles (Lethabo's double wave 15.2 deg, worn 16.5 deg) and half the
/// shallowest real edge of the liners (Matimba's step 60 deg; lifter flanks 73-90 deg).
inline constexpr Real default_smooth_fold_deg = 30;

/// A triangle mesh with its adjacency. Triangle t has edge k from vertex k to vertex (k+1)%3 and
/// normal (v1 - v0) x (v2 - v0) (right-hand rule). Edges are numbered in order of first
/// appearance; a patch is a set of triangles connected through shared edges or vertices. A
/// **smooth surface** is a set of triangles connected through smooth edges: edges of exactly two
/// triangles whose normals (oriented alike across the edge) differ by at most the smooth fold.
class SurfaceMesh {
public:
    SurfaceMesh() = default;
    /// \param vertices    3 doubles per vertex [m]
    /// \param triangles   vertex indices; throws std::invalid_argument on an index out of range or
    ///                    a triangle with a repeated vertex
    /// \param smooth_fold largest fold of a smooth edge [rad], in [0, pi/2)
    SurfaceMesh(std::vector<Real> vertices, std::vector<Triangle> triangles,
                Real smooth_fold = default_smooth_fold_deg * pi / 180);

    int n_vertices() const noexcept { return static_cast<int>(vertices_.size() / 3); }
    int n_triangles() const noexcept { return static_cast<int>(triangles_.size()); }
    int n_edges() const noexcept { return static_cast<int>(edge_vertices_.size()); }
    int n_patches() const noexcept { return n_patches_; }

    const std::vector<Real>& vertices() const noexcept { return vertices_; }
    const std::vector<Triangle>& triangles() const noexcept { return triangles_; }
    Eigen::Map<const Vec3> vertex(int v) const { return Eigen::Map<const Vec3>(&vertices_[3 * v]); }
    const Triangle& triangle(int t) const { return triangles_[t]; }
    /// Global edge id of edge k of triangle t.
    int triangle_edge(int t, int k) const { return triangle_edges_[t][k]; }
    const std::array<int, 2>& edge_vertices(int e) const { return edge_vertices_[e]; }
    std::span<const int> edge_triangles(int e) const {
        return {edge_tris_.data() + edge_tri_start_[e], edge_tris_.data() + edge_tri_start_[e + 1]};
    }
    std::span<const int> vertex_triangles(int v) const {
        return {vert_tris_.data() + vert_tri_start_[v], vert_tris_.data() + vert_tri_start_[v + 1]};
    }
    int patch(int t) const { return patch_[t]; }
    /// Triangles of patch p, ascending.
    std::span<const int> patch_triangles(int p) const {
        return {patch_tris_.data() + patch_start_[p], patch_tris_.data() + patch_start_[p + 1]};
    }
    const Box& patch_box(int p) const { return patch_boxes_[p]; }
    const Box& triangle_box(int t) const { return boxes_[t]; }
    /// The plane of triangle t: unit normal (zero for a degenerate triangle) and offset, so that
    /// normal . p - offset is the signed distance of p from the plane [m].
    struct Plane {
        Vec3 normal = Vec3::Zero();
        Real offset = 0;
    };
    const Plane& plane(int t) const { return planes_[t]; }
    /// Unit normal (right-hand rule), zero for a degenerate triangle.
    Vec3 normal(int t) const;
    Real area(int t) const;
    /// Number of edges with exactly one triangle.
    int n_boundary_edges() const;
    /// The largest fold of a smooth edge [rad].
    Real smooth_fold() const noexcept { return smooth_fold_; }
    /// Whether edge e is smooth (two triangles folded by at most smooth_fold()).
    bool smooth_edge(int e) const { return smooth_edge_[static_cast<std::size_t>(e)] != 0; }
    /// The smooth surface of triangle t: the lowest triangle id of the surface.
    int surface(int t) const { return surface_[static_cast<std::size_t>(t)]; }
    /// The number of smooth surfaces.
    int n_surfaces() const noexcept { return n_surfaces_; }

private:
    std::vector<Real> vertices_;
    std::vector<Triangle> triangles_;
    std::vector<std::array<int, 3>> triangle_edges_;
    std::vector<std::array<int, 2>> edge_vertices_;
    std::vector<int> edge_tri_start_, edge_tris_;
    std::vector<int> vert_tri_start_, vert_tris_;
    std::vector<int> patch_, patch_start_, patch_tris_;
    std::vector<Box> boxes_, patch_boxes_;
    std::vector<Plane> planes_;
    std::vector<char> smooth_edge_;
    std::vector<int> surface_;
    Real smooth_fold_ = 0;
    int n_patches_ = 0, n_surfaces_ = 0;
};

/// Most contacts kept per sphere per surface patch (geometry::surface_contacts), and per smooth
/// surface.
inline constexpr int max_contacts_per_patch = 4;

/// One sphere-surface contact.
struct SurfaceContact {
    int triangle;    ///< triangle holding the contact point
    Feature feature; ///< feature of that triangle
    Vec3 point;      ///< closest point [m]
    Vec3 normal;     ///< unit, from the sphere centre toward the surface
    Real overlap;    ///< radius - distance > 0 [m]
    /// History key within the mesh, 0 <= key < max_contacts_per_patch * n_triangles():
    /// max_contacts_per_patch * (the smooth surface holding the point) + the contact's place
    /// among those of that surface by triangle id (0 but for a sphere that touches one smooth
    /// surface in directions more than its smooth fold apart, e.g. both rims of a groove
    /// narrower than itself). A contact keeps its key while its point moves over the smooth
    /// surface, whatever other contacts come and go.
    int key;
};

/// Sphere-surface contacts of the sphere (centre, radius) with the triangles `candidates` (ids
/// into `mesh`, any order, duplicates allowed; they must include every triangle of the surface
/// closer than `radius`). The rule (docs/geometry.md §2): the closest point q of each triangle
/// within `radius` is a candidate when no other triangle holding q is strictly closer at another
/// point (q is a local minimum of the distance over the surface; faces are never dropped);
/// coincident candidates (within 1e-9 radius) are merged, preferring face, then edge, then
/// vertex; then the candidates of one smooth surface whose directions from the centre differ by
/// at most the mesh's smooth fold are one contact, the nearest (the two faces of a shallow fold:
/// its normal and overlap, on the facet holding it). So folds sharper than the smooth fold give a
/// contact per side, as separate planes would; a flat triangulated plane gives exactly one
/// contact, the plane's. At most max_contacts_per_patch contacts are kept (the deepest),
/// returned ordered by triangle id.
/// \return number of contacts written to `out`.
int surface_contacts(const SurfaceMesh& mesh, std::span<const int> candidates, const Vec3& centre,
                     Real radius, std::array<SurfaceContact, max_contacts_per_patch>& out);

} // namespace mw::geometry
