#include "millwear/geometry/walls.hpp"

#include "millwear/core/error.hpp"

#include <cmath>
#include <utility>

namespace mw::geometry {

void StaticWalls::add_plane(const Vec3& point, const Vec3& normal, TypeId material,
                            const std::string& source, const std::string& key) {
    const Real len = normal.norm();
    if (!std::isfinite(len) || len < 1e-12 || !point.allFinite()) {
        throw InputError(source, key, "plane needs a finite point and a non-zero finite normal");
    }
    if (!meshes_.empty()) {
        // Planes take the first slots; shift the meshes' slots.
        for (MeshEntry& me : meshes_) ++me.slot_base;
    }
    planes_.push_back(Plane{point, normal / len, material});
    ++n_slots_;
}

void StaticWalls::add_mesh(SurfaceMesh mesh, TypeId material) {
    const int slots = max_contacts_per_patch * mesh.n_patches();
    const int facets = mesh.n_triangles();
    meshes_.push_back(MeshEntry{std::move(mesh), material, n_slots_, n_facets_});
    n_slots_ += slots;
    n_facets_ += facets;
}

} // namespace mw::geometry
