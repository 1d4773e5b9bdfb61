#pragma once
// Small meshes shared by the geometry tests.
#include "millwear/geometry/surface_mesh.hpp"

#include <vector>

namespace mw::test {

/// Unit-free box [x0, x1] x [y0, y1] x [z0, z1], 12 triangles, normals outwards.
inline geometry::SurfaceMesh box_mesh(Real x0, Real x1, Real y0, Real y1, Real z0, Real z1) {
    std::vector<Real> v;
    for (const Real x : {x0, x1}) {
        for (const Real y : {y0, y1}) {
            for (const Real z : {z0, z1}) v.insert(v.end(), {x, y, z});
        }
    }
    auto id = [](int i, int j, int k) { return 4 * i + 2 * j + k; };
    const int quads[6][4] = {{id(0, 0, 0), id(0, 0, 1), id(0, 1, 1), id(0, 1, 0)},
                             {id(1, 0, 0), id(1, 1, 0), id(1, 1, 1), id(1, 0, 1)},
                             {id(0, 0, 0), id(1, 0, 0), id(1, 0, 1), id(0, 0, 1)},
                             {id(0, 1, 0), id(0, 1, 1), id(1, 1, 1), id(1, 1, 0)},
                             {id(0, 0, 0), id(0, 1, 0), id(1, 1, 0), id(1, 0, 0)},
                             {id(0, 0, 1), id(1, 0, 1), id(1, 1, 1), id(0, 1, 1)}};
    std::vector<geometry::Triangle> t;
    for (const auto& q : quads) {
        t.push_back({q[0], q[1], q[2]});
        t.push_back({q[0], q[2], q[3]});
    }
    return geometry::SurfaceMesh(std::move(v), std::move(t));
}

} // namespace mw::test
