#include "millwear/geometry/surface_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>

namespace mw::geometry {

namespace {

/// Compressed rows from (row, value) pairs, rows sorted, values in insertion order.
void build_csr(int n_rows, const std::vector<std::pair<int, int>>& pairs, std::vector<int>& start,
               std::vector<int>& values) {
    start.assign(static_cast<std::size_t>(n_rows) + 1, 0);
    for (const auto& pr : pairs) ++start[static_cast<std::size_t>(pr.first) + 1];
    std::partial_sum(start.begin(), start.end(), start.begin());
    values.resize(pairs.size());
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (const auto& pr : pairs) values[static_cast<std::size_t>(fill[pr.first]++)] = pr.second;
}

int find_root(std::vector<int>& parent, int a) {
    while (parent[a] != a) {
        parent[a] = parent[parent[a]];
        a = parent[a];
    }
    return a;
}

} // namespace

SurfaceMesh::SurfaceMesh(std::vector<Real> vertices, std::vector<Triangle> triangles,
                         Real smooth_fold)
    : vertices_(std::move(vertices))
    , triangles_(std::move(triangles))
    , smooth_fold_(smooth_fold) {
    if (!(smooth_fold >= 0 && smooth_fold < pi / 2)) {
        throw std::invalid_argument("SurfaceMesh: smooth fold " + std::to_string(smooth_fold) +
                                    " rad outside [0, pi/2)");
    }
    if (vertices_.size() % 3 != 0) {
        throw std::invalid_argument("SurfaceMesh: vertex array length is not a multiple of 3");
    }
    const int nv = n_vertices();
    const int nt = n_triangles();
    for (int t = 0; t < nt; ++t) {
        const auto& tri = triangles_[t];
        for (int k = 0; k < 3; ++k) {
            if (tri[k] < 0 || tri[k] >= nv) {
                throw std::invalid_argument("SurfaceMesh: triangle " + std::to_string(t) +
                                            " has vertex index " + std::to_string(tri[k]) +
                                            " outside [0, " + std::to_string(nv) + ")");
            }
        }
        if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) {
            throw std::invalid_argument("SurfaceMesh: triangle " + std::to_string(t) +
                                        " repeats a vertex");
        }
    }
    // Edges, numbered in order of first appearance.
    std::map<std::pair<int, int>, int> edge_id;
    triangle_edges_.assign(triangles_.size(), std::array<int, 3>{-1, -1, -1});
    std::vector<std::pair<int, int>> edge_tri_pairs, vert_tri_pairs;
    for (int t = 0; t < nt; ++t) {
        for (int k = 0; k < 3; ++k) {
            const int a = triangles_[t][k], b = triangles_[t][(k + 1) % 3];
            const auto key = std::minmax(a, b);
            auto [it, inserted] = edge_id.try_emplace({key.first, key.second}, n_edges());
            if (inserted) edge_vertices_.push_back({key.first, key.second});
            triangle_edges_[t][k] = it->second;
            edge_tri_pairs.emplace_back(it->second, t);
            vert_tri_pairs.emplace_back(triangles_[t][k], t);
        }
    }
    std::stable_sort(edge_tri_pairs.begin(), edge_tri_pairs.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    std::stable_sort(vert_tri_pairs.begin(), vert_tri_pairs.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    build_csr(n_edges(), edge_tri_pairs, edge_tri_start_, edge_tris_);
    build_csr(nv, vert_tri_pairs, vert_tri_start_, vert_tris_);

    // Patches: union-find over shared vertices (hence also shared edges).
    std::vector<int> parent(static_cast<std::size_t>(nt));
    std::iota(parent.begin(), parent.end(), 0);
    for (int v = 0; v < nv; ++v) {
        const auto tris = vertex_triangles(v);
        for (std::size_t q = 1; q < tris.size(); ++q) {
            const int ra = find_root(parent, tris[0]), rb = find_root(parent, tris[q]);
            if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
        }
    }
    patch_.assign(static_cast<std::size_t>(nt), -1);
    std::vector<int> root_patch(static_cast<std::size_t>(nt), -1);
    for (int t = 0; t < nt; ++t) {
        const int r = find_root(parent, t);
        if (root_patch[r] < 0) root_patch[r] = n_patches_++;
        patch_[t] = root_patch[r];
    }
    std::vector<std::pair<int, int>> patch_pairs;
    for (int t = 0; t < nt; ++t) patch_pairs.emplace_back(patch_[t], t);
    std::stable_sort(patch_pairs.begin(), patch_pairs.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    build_csr(n_patches_, patch_pairs, patch_start_, patch_tris_);
    boxes_.assign(triangles_.size(), Box{});
    patch_boxes_.assign(static_cast<std::size_t>(n_patches_), Box{});
    planes_.assign(triangles_.size(), Plane{});
    for (int t = 0; t < nt; ++t) {
        for (int k = 0; k < 3; ++k) boxes_[t].add(vertex(triangles_[t][k]));
        patch_boxes_[patch_[t]].add(boxes_[t].lo);
        patch_boxes_[patch_[t]].add(boxes_[t].hi);
        const Vec3 n = normal(t);
        planes_[t] = {n, n.dot(vertex(triangles_[t][0]))};
    }

    // Smooth edges: two triangles whose normals, oriented alike (the edge run in opposite
    // directions by the two), differ by at most the smooth fold (1e-12 of slack in the cosine:
    // coplanar triangles are smooth at a fold of 0 whatever the rounding of their normals).
    // Smooth surfaces: union-find over them, each named by its lowest triangle id.
    const Real cos_fold = std::cos(smooth_fold_) - Real(1e-12);
    smooth_edge_.assign(static_cast<std::size_t>(n_edges()), 0);
    std::iota(parent.begin(), parent.end(), 0);
    const auto runs_forward = [&](int t, int e) {
        for (int k = 0; k < 3; ++k) {
            if (triangle_edges_[t][k] == e) return triangles_[t][k] == edge_vertices_[e][0];
        }
        return false;
    };
    for (int e = 0; e < n_edges(); ++e) {
        const auto tris = edge_triangles(e);
        if (tris.size() != 2) continue;
        const Vec3& n0 = planes_[tris[0]].normal;
        const Vec3& n1 = planes_[tris[1]].normal;
        const Real same = runs_forward(tris[0], e) == runs_forward(tris[1], e) ? -1 : 1;
        if (n0.squaredNorm() == 0 || n1.squaredNorm() == 0 || !(same * n0.dot(n1) >= cos_fold))
            continue;
        smooth_edge_[static_cast<std::size_t>(e)] = 1;
        const int ra = find_root(parent, tris[0]), rb = find_root(parent, tris[1]);
        if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
    }
    surface_.assign(static_cast<std::size_t>(nt), -1);
    for (int t = 0; t < nt; ++t) {
        surface_[t] = find_root(parent, t); // the root is the lowest id of its set
        n_surfaces_ += surface_[t] == t ? 1 : 0;
    }
}

Vec3 SurfaceMesh::normal(int t) const {
    const auto& tri = triangles_[t];
    const Vec3 n = (vertex(tri[1]) - vertex(tri[0])).cross(vertex(tri[2]) - vertex(tri[0]));
    const Real len = n.norm();
    return len > 0 ? Vec3(n / len) : Vec3::Zero();
}

Real SurfaceMesh::area(int t) const {
    const auto& tri = triangles_[t];
    return Real(0.5) *
           (vertex(tri[1]) - vertex(tri[0])).cross(vertex(tri[2]) - vertex(tri[0])).norm();
}

int SurfaceMesh::n_boundary_edges() const {
    int count = 0;
    for (int e = 0; e < n_edges(); ++e) count += edge_triangles(e).size() == 1 ? 1 : 0;
    return count;
}

namespace {

struct Hit {
    int triangle;
    Feature feature;
    Vec3 point;
    Real d2;
    bool keep;
};

int feature_rank(Feature f) {
    return f == Feature::face ? 0 : (is_edge(f) ? 1 : 2);
}

} // namespace

int surface_contacts(const SurfaceMesh& mesh, std::span<const int> candidates, const Vec3& centre,
                     Real radius, std::array<SurfaceContact, max_contacts_per_patch>& out) {
    constexpr std::size_t inline_capacity = 48;
    std::array<Hit, inline_capacity> inline_hits;
    std::vector<Hit> heap_hits;
    std::size_t n_hits = 0;
    auto hit_at = [&](std::size_t q) -> Hit& {
        return q < inline_capacity ? inline_hits[q] : heap_hits[q - inline_capacity];
    };
    const Real r2 = radius * radius;
    // A triangle whose plane is farther than the radius cannot be closer: half the candidates
    // that pass the box test are rejected here. The margin (1e-9 of the radius, 1e-12 of the
    // coordinates) is far above the round-off of the plane distance and of the closest point, so
    // no triangle that the exact test below would take is dropped.
    const Real far = radius * (1 + 1e-9) + 1e-12 * centre.cwiseAbs().maxCoeff();
    for (const int t : candidates) {
        if (!mesh.triangle_box(t).touches(centre, radius)) continue;
        const SurfaceMesh::Plane& pl = mesh.plane(t);
        if (std::abs(pl.normal.dot(centre) - pl.offset) >= far + 1e-12 * std::abs(pl.offset))
            continue;
        bool seen = false;
        for (std::size_t q = 0; q < n_hits && !seen; ++q) seen = hit_at(q).triangle == t;
        if (seen) continue;
        const auto& tri = mesh.triangle(t);
        const ClosestPoint cp = closest_point_triangle(centre, mesh.vertex(tri[0]),
                                                       mesh.vertex(tri[1]), mesh.vertex(tri[2]));
        const Real d2 = (cp.point - centre).squaredNorm();
        if (d2 >= r2) continue;
        const Hit h{t, cp.feature, cp.point, d2, true};
        if (n_hits < inline_capacity) {
            inline_hits[n_hits] = h;
        } else {
            heap_hits.push_back(h);
        }
        ++n_hits;
    }
    if (n_hits == 0) return 0;
    auto hit_of = [&](int t) -> std::ptrdiff_t {
        for (std::size_t q = 0; q < n_hits; ++q) {
            if (hit_at(q).triangle == t) return static_cast<std::ptrdiff_t>(q);
        }
        return -1;
    };
    // Local-minimum test: drop an edge/vertex point if a triangle holding it is strictly closer
    // at another point. A holder whose closest point is the same point (within 1e-9 radius)
    // sees the same minimum: their distances differ by round-off only and do not decide.
    const Real merge2 = Real(1e-18) * r2;
    for (std::size_t q = 0; q < n_hits; ++q) {
        Hit& h = hit_at(q);
        if (h.feature == Feature::face) continue;
        const int k = feature_index(h.feature);
        std::span<const int> holders = is_edge(h.feature)
                                           ? mesh.edge_triangles(mesh.triangle_edge(h.triangle, k))
                                           : mesh.vertex_triangles(mesh.triangle(h.triangle)[k]);
        for (const int t : holders) {
            if (t == h.triangle) continue;
            const std::ptrdiff_t u = hit_of(t);
            if (u < 0) continue;
            const Hit& o = hit_at(static_cast<std::size_t>(u));
            if (o.d2 < h.d2 && (o.point - h.point).squaredNorm() > merge2) {
                h.keep = false;
                break;
            }
        }
    }
    // Merge coincident contacts: keep the best ranked (face, edge, vertex; then lower id; the
    // distances of coincident points differ by round-off only, so they do not decide).
    auto better = [](const Hit& a, const Hit& b) {
        const int ra = feature_rank(a.feature), rb = feature_rank(b.feature);
        if (ra != rb) return ra < rb;
        return a.triangle < b.triangle;
    };
    std::size_t n_kept = 0;
    for (std::size_t q = 0; q < n_hits; ++q) {
        Hit& a = hit_at(q);
        if (!a.keep) continue;
        for (std::size_t u = q + 1; u < n_hits; ++u) {
            Hit& b = hit_at(u);
            if (!b.keep || (a.point - b.point).squaredNorm() > merge2) continue;
            if (better(b, a)) {
                a.keep = false;
                break;
            }
            b.keep = false;
        }
        n_kept += a.keep ? 1 : 0;
    }
    // Canonical triangle of an edge or vertex contact: the lowest id among the triangles holding
    // the feature that report the same point (which of them survived the strict test above is
    // decided by round-off; the result must not depend on the frame the mesh is in).
    for (std::size_t q = 0; q < n_hits; ++q) {
        Hit& h = hit_at(q);
        if (!h.keep || h.feature == Feature::face) continue;
        const int k = feature_index(h.feature);
        std::span<const int> holders = is_edge(h.feature)
                                           ? mesh.edge_triangles(mesh.triangle_edge(h.triangle, k))
                                           : mesh.vertex_triangles(mesh.triangle(h.triangle)[k]);
        std::size_t pick = q;
        for (const int t : holders) {
            if (t >= hit_at(pick).triangle) continue;
            const std::ptrdiff_t u = hit_of(t);
            if (u < 0) continue;
            const Hit& o = hit_at(static_cast<std::size_t>(u));
            if (o.feature != Feature::face && (o.point - h.point).squaredNorm() <= merge2)
                pick = static_cast<std::size_t>(u);
        }
        if (pick != q) {
            const Hit chosen = hit_at(pick);
            h = chosen;
            h.keep = true;
        }
    }
    // One contact per smooth surface and direction: the local minima of one smooth surface
    // whose contact normals differ by at most its smooth fold (the two faces of a shallow fold)
    // are one contact, the nearest; those farther apart (both rims of a groove narrower than the
    // ball) stay separate. The deepest first (then the lower triangle id); at most
    // max_contacts_per_patch, the deepest.
    std::array<const Hit*, max_contacts_per_patch> best{};
    int n_best = 0;
    if (n_kept == 1) {
        for (std::size_t q = 0; q < n_hits && n_best == 0; ++q)
            if (hit_at(q).keep) best[n_best++] = &hit_at(q);
    } else {
        const Real cos_fold = std::cos(mesh.smooth_fold()) - Real(1e-12);
        auto deeper = [](const Hit* a, const Hit* b) {
            return a->d2 != b->d2 ? a->d2 < b->d2 : a->triangle < b->triangle;
        };
        // the kept hits by depth (few: an insertion sort of pointers)
        constexpr std::size_t inline_order = 16;
        std::array<const Hit*, inline_order> inline_sorted;
        std::vector<const Hit*> heap_sorted;
        if (n_kept > inline_order) heap_sorted.resize(n_kept);
        const Hit** sorted = n_kept > inline_order ? heap_sorted.data() : inline_sorted.data();
        std::size_t n_sorted = 0;
        for (std::size_t q = 0; q < n_hits; ++q) {
            const Hit* h = &hit_at(q);
            if (!h->keep) continue;
            std::size_t w = n_sorted++;
            for (; w > 0 && deeper(h, sorted[w - 1]); --w) sorted[w] = sorted[w - 1];
            sorted[w] = h;
        }
        for (std::size_t q = 0; q < n_sorted && n_best < max_contacts_per_patch; ++q) {
            const Hit* h = sorted[q];
            const Vec3 dir = h->point - centre;
            bool merged = false;
            for (int u = 0; u < n_best && !merged; ++u) {
                if (mesh.surface(best[u]->triangle) != mesh.surface(h->triangle)) continue;
                const Vec3 other = best[u]->point - centre;
                // cos of the angle between the two directions, without a square root when both
                // lengths are far from zero
                const Real dn = dir.squaredNorm() * other.squaredNorm();
                merged = dn > 0 ? dir.dot(other) >= cos_fold * std::sqrt(dn) : true;
            }
            if (!merged) best[n_best++] = h;
        }
    }
    for (int q = 1; q < n_best; ++q) { // insertion sort by triangle id (at most 4 entries)
        for (int u = q; u > 0 && best[u]->triangle < best[u - 1]->triangle; --u) {
            std::swap(best[u], best[u - 1]);
        }
    }
    for (int q = 0; q < n_best; ++q) {
        const Hit& h = *best[q];
        const Real d = std::sqrt(h.d2);
        Vec3 n;
        if (d > Real(1e-12) * radius) {
            n = (h.point - centre) / d;
        } else {
            n = -mesh.normal(h.triangle); // centre on the surface: push out along the face normal
        }
        // the key: the smooth surface, and the contact's place among those of that surface
        const int surface = mesh.surface(h.triangle);
        int place = 0;
        for (int u = 0; u < q; ++u) place += mesh.surface(best[u]->triangle) == surface ? 1 : 0;
        out[q] = SurfaceContact{h.triangle, h.feature,  h.point,
                                n,          radius - d, max_contacts_per_patch * surface + place};
    }
    return n_best;
}

} // namespace mw::geometry
