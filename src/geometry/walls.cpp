#include "millwear/geometry/walls.hpp"

#include "millwear/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace mw::geometry {

void StaticWalls::add_plane(const Vec3& point, const Vec3& normal, TypeId material,
                            const std::string& source, const std::string& key) {
    const Real len = normal.norm();
    if (!std::isfinite(len) || len < 1e-12 || !point.allFinite()) {
        throw InputError(source, key, "plane needs a finite point and a non-zero finite normal");
    }
    // Planes take the first slots; shift the meshes' slots.
    for (MeshEntry& me : meshes_) ++me.slot_base;
    planes_.push_back(Plane{point, normal / len, material});
    ++n_slots_;
}

void StaticWalls::add_mesh(SurfaceMesh mesh, TypeId material) {
    const int slots = max_contacts_per_patch * mesh.n_triangles(); // SurfaceContact::key
    const int facets = mesh.n_triangles();
    MeshEntry me{std::move(mesh), material, n_slots_,  n_facets_, Box{},
                 Vec3::Zero(),    1,        {1, 1, 1}, {},        {}};
    const SurfaceMesh& m = me.mesh;
    const int nt = m.n_triangles();
    std::vector<Real> extent;
    for (int t = 0; t < nt; ++t) {
        me.box.add(m.triangle_box(t).lo);
        me.box.add(m.triangle_box(t).hi);
        extent.push_back((m.triangle_box(t).hi - m.triangle_box(t).lo).maxCoeff());
    }
    if (nt > 0) {
        // Cell size: the median triangle extent, enlarged until the grid has at most 4 nt + 64
        // cells; 1 cell for tiny meshes.
        std::nth_element(extent.begin(), extent.begin() + nt / 2, extent.end());
        const Vec3 span = (me.box.hi - me.box.lo).cwiseMax(Vec3::Constant(1e-300));
        Real cell = std::max(extent[static_cast<std::size_t>(nt / 2)], span.maxCoeff() / 256);
        auto count = [&](Real h) {
            Real c = 1;
            for (int d = 0; d < 3; ++d) c *= std::max(1.0, std::ceil(span[d] / h));
            return c;
        };
        while (count(cell) > 4.0 * nt + 64) cell *= 1.25;
        me.cell = cell;
        me.grid_lo = me.box.lo;
        for (int d = 0; d < 3; ++d) {
            me.dims[d] = std::max(1, static_cast<int>(std::ceil(span[d] / cell)));
        }
        auto index = [&](const Vec3& p, int d) {
            return std::clamp(static_cast<int>(std::floor((p[d] - me.grid_lo[d]) / cell)), 0,
                              me.dims[d] - 1);
        };
        const std::size_t n_cells = static_cast<std::size_t>(me.dims[0]) * me.dims[1] * me.dims[2];
        std::vector<std::vector<int>> cells(n_cells);
        for (int t = 0; t < nt; ++t) {
            const Box& b = m.triangle_box(t);
            for (int i = index(b.lo, 0); i <= index(b.hi, 0); ++i) {
                for (int j = index(b.lo, 1); j <= index(b.hi, 1); ++j) {
                    for (int k = index(b.lo, 2); k <= index(b.hi, 2); ++k) {
                        cells[(static_cast<std::size_t>(i) * me.dims[1] + j) * me.dims[2] + k]
                            .push_back(t);
                    }
                }
            }
        }
        me.cell_start.assign(1, 0);
        for (const auto& c : cells) {
            me.cell_tris.insert(me.cell_tris.end(), c.begin(), c.end());
            me.cell_start.push_back(static_cast<int>(me.cell_tris.size()));
        }
    }
    meshes_.push_back(std::move(me));
    n_slots_ += slots;
    n_facets_ += facets;
}

void StaticWalls::mesh_contacts(const MeshEntry& me, const Vec3& centre, Real radius, Sink out,
                                void* ctx) {
    if (me.cell_start.empty() || !me.box.touches(centre, radius)) return;
    std::array<int, 3> lo{}, hi{};
    for (int d = 0; d < 3; ++d) {
        lo[d] =
            std::clamp(static_cast<int>(std::floor((centre[d] - radius - me.grid_lo[d]) / me.cell)),
                       0, me.dims[d] - 1);
        hi[d] =
            std::clamp(static_cast<int>(std::floor((centre[d] + radius - me.grid_lo[d]) / me.cell)),
                       0, me.dims[d] - 1);
    }
    constexpr std::size_t inline_capacity = 256;
    std::array<int, inline_capacity> inline_cand;
    std::vector<int> heap_cand;
    std::size_t n = 0;
    for (int i = lo[0]; i <= hi[0]; ++i) {
        for (int j = lo[1]; j <= hi[1]; ++j) {
            for (int k = lo[2]; k <= hi[2]; ++k) {
                const std::size_t c =
                    (static_cast<std::size_t>(i) * me.dims[1] + j) * me.dims[2] + k;
                for (int q = me.cell_start[c]; q < me.cell_start[c + 1]; ++q) {
                    const int t = me.cell_tris[static_cast<std::size_t>(q)];
                    if (!me.mesh.triangle_box(t).touches(centre, radius)) continue;
                    if (n < inline_capacity) {
                        inline_cand[n++] = t;
                    } else {
                        if (heap_cand.empty())
                            heap_cand.assign(inline_cand.begin(), inline_cand.end());
                        heap_cand.push_back(t);
                    }
                }
            }
        }
    }
    std::span<int> cand =
        heap_cand.empty() ? std::span<int>(inline_cand.data(), n) : std::span<int>(heap_cand);
    const SurfaceMesh& m = me.mesh;
    std::sort(cand.begin(), cand.end(), [&m](int a, int b) {
        return m.patch(a) != m.patch(b) ? m.patch(a) < m.patch(b) : a < b;
    });
    const auto end = std::unique(cand.begin(), cand.end());
    std::array<SurfaceContact, max_contacts_per_patch> found;
    for (auto first = cand.begin(); first != end;) {
        const int p = m.patch(*first);
        auto last = first;
        while (last != end && m.patch(*last) == p) ++last;
        const int nc = surface_contacts(
            m, std::span<const int>(&*first, static_cast<std::size_t>(last - first)), centre,
            radius, found);
        for (int q = 0; q < nc; ++q) {
            const SurfaceContact& c = found[q];
            out(ctx, WallContact{me.slot_base + c.key, me.facet_base + c.triangle, me.material,
                                 WallKind::mesh, c.point, c.normal, c.overlap, Vec3::Zero()});
        }
        first = last;
    }
}

} // namespace mw::geometry
