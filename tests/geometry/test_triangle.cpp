#include "millwear/geometry/triangle.hpp"

#include <catch2/catch.hpp>

#include <random>

using mw::Real;
using mw::Vec3;
using namespace mw::geometry;

namespace {
const Vec3 A(0, 0, 0), B(1, 0, 0), C(0, 1, 0);
}

TEST_CASE("closest point: face, edges and vertices of a triangle", "[geometry][triangle]") {
    struct Case {
        Vec3 p, expect;
        Feature f;
    };
    const Case cases[] = {
        {{0.2, 0.3, 1.0}, {0.2, 0.3, 0}, Feature::face},
        {{0.2, 0.3, -2.0}, {0.2, 0.3, 0}, Feature::face},
        {{0.5, -1.0, 0.3}, {0.5, 0, 0}, Feature::edge0},
        {{1.0, 1.0, 0.5}, {0.5, 0.5, 0}, Feature::edge1},
        {{-1.0, 0.5, 0.0}, {0, 0.5, 0}, Feature::edge2},
        {{-1.0, -1.0, 2.0}, {0, 0, 0}, Feature::vertex0},
        {{2.0, -0.5, 0.0}, {1, 0, 0}, Feature::vertex1},
        {{-0.5, 2.0, 0.1}, {0, 1, 0}, Feature::vertex2},
    };
    for (const auto& c : cases) {
        const ClosestPoint cp = closest_point_triangle(c.p, A, B, C);
        CAPTURE(c.p.transpose());
        CHECK(cp.feature == c.f);
        CHECK((cp.point - c.expect).norm() < 1e-15);
    }
    CHECK(feature_index(Feature::edge2) == 2);
    CHECK(feature_index(Feature::vertex1) == 1);
    CHECK(is_edge(Feature::edge1));
    CHECK(!is_edge(Feature::vertex1));
    CHECK(is_vertex(Feature::vertex0));
}

TEST_CASE("closest point is the minimum over the triangle (random)", "[geometry][triangle]") {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<Real> u(-2, 2), w(0, 1);
    int faces = 0, edges = 0, vertices = 0;
    for (int trial = 0; trial < 2000; ++trial) {
        const Vec3 a(u(rng), u(rng), u(rng)), b(u(rng), u(rng), u(rng)), c(u(rng), u(rng), u(rng));
        const Vec3 p(u(rng), u(rng), u(rng));
        const ClosestPoint cp = closest_point_triangle(p, a, b, c);
        const Real d = (p - cp.point).norm();
        for (int k = 0; k < 100; ++k) {
            Real x = w(rng), y = w(rng);
            if (x + y > 1) {
                x = 1 - x;
                y = 1 - y;
            }
            const Vec3 q = a + x * (b - a) + y * (c - a);
            REQUIRE(d <= (p - q).norm() + 1e-12);
        }
        faces += cp.feature == Feature::face;
        edges += is_edge(cp.feature);
        vertices += is_vertex(cp.feature);
        // The point lies on its feature.
        if (is_vertex(cp.feature)) {
            const Vec3* v[3] = {&a, &b, &c};
            CHECK((cp.point - *v[feature_index(cp.feature)]).norm() < 1e-15);
        }
    }
    CHECK(faces > 100);
    CHECK(edges > 100);
    CHECK(vertices > 100);
}

TEST_CASE("degenerate triangle falls back to its edges", "[geometry][triangle]") {
    const ClosestPoint cp =
        closest_point_triangle(Vec3(0.5, 1, 0), Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0));
    CHECK(cp.point.isApprox(Vec3(0.5, 0, 0)));
    CHECK(is_edge(cp.feature));
}
