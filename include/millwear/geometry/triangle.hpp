#pragma once
/// \file
/// Closest point of a point to a triangle, with the feature (face, edge k, vertex k) it lies on.
/// Edge k joins vertex k to vertex (k + 1) mod 3. Reference: C. Ericson, Real-Time Collision
/// Detection (2005) §5.1.5, reformulated with an explicit tolerance so that a point on a shared
/// edge or vertex is classified the same way from every triangle that holds it.
#include "millwear/core/types.hpp"

#include <algorithm>
#include <cstdint>

namespace mw::geometry {

/// Where on a triangle the closest point lies.
enum class Feature : std::uint8_t { face, edge0, edge1, edge2, vertex0, vertex1, vertex2 };

inline constexpr bool is_edge(Feature f) noexcept {
    return f == Feature::edge0 || f == Feature::edge1 || f == Feature::edge2;
}
inline constexpr bool is_vertex(Feature f) noexcept {
    return f == Feature::vertex0 || f == Feature::vertex1 || f == Feature::vertex2;
}
/// Local index 0..2 of the edge or vertex (0 for a face).
inline constexpr int feature_index(Feature f) noexcept {
    const int v = static_cast<int>(f);
    return v == 0 ? 0 : (v - 1) % 3;
}

struct ClosestPoint {
    Vec3 point;      ///< closest point on the closed triangle [m]
    Feature feature; ///< the feature whose relative interior holds `point`
};

/// Relative tolerance of the feature classification: a barycentric coordinate (or an edge
/// parameter) within this of 0 or 1 counts as lying on the edge (vertex).
inline constexpr Real feature_tolerance = 1e-12;

/// Closest point of `p` on triangle (a, b, c) and its feature. A degenerate triangle (zero area)
/// is handled through its edges.
inline ClosestPoint closest_point_triangle(const Vec3& p, const Vec3& a, const Vec3& b,
                                           const Vec3& c) noexcept {
    const Vec3 ab = b - a, ac = c - a;
    const Vec3 n = ab.cross(ac);
    const Real n2 = n.squaredNorm();
    const Real scale2 = std::max({ab.squaredNorm(), ac.squaredNorm(), (c - b).squaredNorm()});
    if (n2 > 1e-24 * scale2 * scale2) {
        // Barycentric coordinates of the projection of p onto the plane.
        const Vec3 ap = p - a;
        const Real w1 = n.dot(ap.cross(ac)) / n2; // weight of b
        const Real w2 = n.dot(ab.cross(ap)) / n2; // weight of c
        const Real w0 = Real(1) - w1 - w2;        // weight of a
        if (w0 > feature_tolerance && w1 > feature_tolerance && w2 > feature_tolerance) {
            return {a + w1 * ab + w2 * ac, Feature::face};
        }
    }
    // Otherwise the closest point lies on the boundary: the best of the three edges.
    const Vec3* v[3] = {&a, &b, &c};
    Real best_d2 = -1;
    ClosestPoint best{a, Feature::vertex0};
    for (int k = 0; k < 3; ++k) {
        const Vec3& p0 = *v[k];
        const Vec3& p1 = *v[(k + 1) % 3];
        const Vec3 e = p1 - p0;
        const Real e2 = e.squaredNorm();
        Real t = e2 > 0 ? (p - p0).dot(e) / e2 : Real(0);
        ClosestPoint cand;
        if (t <= feature_tolerance) {
            cand = {p0, static_cast<Feature>(4 + k)};
        } else if (t >= Real(1) - feature_tolerance) {
            cand = {p1, static_cast<Feature>(4 + (k + 1) % 3)};
        } else {
            cand = {p0 + t * e, static_cast<Feature>(1 + k)};
        }
        const Real d2 = (p - cand.point).squaredNorm();
        if (best_d2 < 0 || d2 < best_d2) {
            best_d2 = d2;
            best = cand;
        }
    }
    return best;
}

} // namespace mw::geometry
