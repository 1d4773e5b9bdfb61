#pragma once
/// \file
/// Static walls of generic scenes: infinite planes and triangle meshes that do not move.
#include "millwear/geometry/surface_mesh.hpp"
#include "millwear/geometry/wall_contact.hpp"

#include <string>
#include <type_traits>
#include <vector>

namespace mw::geometry {

/// A set of static walls. Slots (history keys): plane p -> p; then each mesh's contact keys
/// (SurfaceContact::key, max_contacts_per_patch per triangle) after those of the meshes before it.
/// Facets: the triangles of the meshes in the order they were added (planes have facet -1).
/// Mesh candidates come from a uniform grid over each mesh (cell about the size of a triangle),
/// then each triangle's box; the contact rule runs per patch (surface_contacts()).
class StaticWalls {
public:
    /// Infinite one-sided plane through `point` with unit `normal` pointing to the side the balls
    /// are on. A ball is in contact when (c - point).n < radius; overlap = radius - (c - point).n.
    /// Throws mw::InputError(source, key, ...) for a zero or non-finite normal.
    void add_plane(const Vec3& point, const Vec3& normal, TypeId material,
                   const std::string& source = "<walls>", const std::string& key = "walls.normal");
    /// A static triangle mesh (contacts per patch by surface_contacts(), with the mesh's own
    /// smooth fold).
    void add_mesh(SurfaceMesh mesh, TypeId material);

    int n_slots() const noexcept { return n_slots_; }
    int n_facets() const noexcept { return n_facets_; }
    int n_planes() const noexcept { return static_cast<int>(planes_.size()); }
    int n_meshes() const noexcept { return static_cast<int>(meshes_.size()); }
    const SurfaceMesh& mesh(int q) const { return meshes_[q].mesh; }

    /// Calls f(const WallContact&) for every contact of the ball (centre, radius), planes first,
    /// then meshes in order, patches ascending, contacts of a patch by triangle id.
    template <class F> void for_each_contact(const Vec3& centre, Real radius, F&& f) const {
        for (std::size_t p = 0; p < planes_.size(); ++p) {
            const Plane& pl = planes_[p];
            const Real d = (centre - pl.point).dot(pl.normal);
            if (d >= radius) continue;
            f(WallContact{static_cast<int>(p), -1, pl.material, WallKind::plane,
                          Vec3(centre - d * pl.normal), Vec3(-pl.normal), radius - d,
                          Vec3::Zero()});
        }
        for (const MeshEntry& me : meshes_)
            mesh_contacts(me, centre, radius, &sink<F>,
                          const_cast<void*>(static_cast<const void*>(&f)));
    }

private:
    struct Plane {
        Vec3 point, normal;
        TypeId material;
    };
    /// A mesh with a uniform grid of its triangles (each listed in every cell its box overlaps).
    struct MeshEntry {
        SurfaceMesh mesh;
        TypeId material;
        int slot_base, facet_base;
        Box box;
        Vec3 grid_lo;
        Real cell = 1;
        std::array<int, 3> dims{1, 1, 1};
        std::vector<int> cell_start, cell_tris;
    };
    using Sink = void (*)(void*, const WallContact&);
    template <class F> static void sink(void* ctx, const WallContact& c) {
        (*static_cast<std::remove_reference_t<F>*>(ctx))(c);
    }
    static void mesh_contacts(const MeshEntry& me, const Vec3& centre, Real radius, Sink out,
                              void* ctx);
    std::vector<Plane> planes_;
    std::vector<MeshEntry> meshes_;
    int n_slots_ = 0, n_facets_ = 0;
};

/// The inside of the box [lo, hi] as six planes facing in (`open_top`: no plane at y = hi.y),
/// for test and benchmark beds.
inline StaticWalls box_walls(const Vec3& lo, const Vec3& hi, TypeId material,
                             bool open_top = false) {
    StaticWalls w;
    for (int d = 0; d < 3; ++d) {
        Vec3 n = Vec3::Zero();
        n[d] = 1;
        w.add_plane(lo, n, material);
        if (!(open_top && d == 1)) w.add_plane(hi, -n, material);
    }
    return w;
}

} // namespace mw::geometry
