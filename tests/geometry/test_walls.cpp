#include "millwear/core/error.hpp"
#include "millwear/geometry/walls.hpp"

#include <catch2/catch.hpp>

#include "mesh_fixtures.hpp"
#include <random>
#include <vector>

using mw::Real;
using mw::Vec3;
using namespace mw::geometry;

TEST_CASE("StaticWalls: planes and meshes, slots and facets", "[geometry][walls]") {
    StaticWalls w;
    w.add_mesh(mw::test::box_mesh(2, 3, 0, 1, 0, 1), 4);
    w.add_plane(Vec3(0, -1, 0), Vec3(0, 2, 0), 1);
    // One more mesh with two patches.
    SurfaceMesh two = mw::test::box_mesh(-3, -2, 0, 1, 0, 1);
    {
        std::vector<Real> v = two.vertices();
        std::vector<Triangle> t = two.triangles();
        const SurfaceMesh far = mw::test::box_mesh(10, 11, 0, 1, 0, 1);
        for (auto tri : far.triangles()) {
            for (int& q : tri) q += two.n_vertices();
            t.push_back(tri);
        }
        v.insert(v.end(), far.vertices().begin(), far.vertices().end());
        two = SurfaceMesh(std::move(v), std::move(t));
    }
    w.add_mesh(two, 5);
    // keys: the plane's, then 4 per triangle of each mesh (SurfaceContact::key)
    CHECK(w.n_slots() == 1 + 4 * 12 + 4 * 24);
    CHECK(w.n_facets() == 12 + 24);
    std::vector<WallContact> got;
    auto collect = [&](const WallContact& c) { got.push_back(c); };
    // Ball resting on the plane y = -1.
    w.for_each_contact(Vec3(0, -0.95, 0), 0.1, collect);
    REQUIRE(got.size() == 1);
    CHECK(got[0].slot == 0);
    CHECK(got[0].facet == -1);
    CHECK(got[0].kind == WallKind::plane);
    CHECK(got[0].material == 1);
    CHECK(got[0].overlap == Approx(0.05));
    CHECK(got[0].normal.isApprox(Vec3(0, -1, 0)));
    CHECK(got[0].point.isApprox(Vec3(0, -1, 0)));
    CHECK(got[0].wall_velocity.norm() == 0);
    // Ball against the x = 2 face of the first box.
    got.clear();
    w.for_each_contact(Vec3(1.95, 0.5, 0.5), 0.1, collect);
    REQUIRE(got.size() == 1);
    CHECK(got[0].slot == 1 + 4 * mw::test::box_mesh(2, 3, 0, 1, 0, 1).surface(got[0].facet));
    CHECK(got[0].kind == WallKind::mesh);
    CHECK(got[0].material == 4);
    CHECK(got[0].facet >= 0);
    CHECK(got[0].facet < 12);
    CHECK(got[0].overlap == Approx(0.05));
    CHECK(got[0].normal.isApprox(Vec3(1, 0, 0)));
    // Ball on the far box (second patch of the second mesh): slot 1 + 4 * 12 + its key, facet
    // >= 24.
    got.clear();
    w.for_each_contact(Vec3(10.5, 1.02, 0.5), 0.05, collect);
    REQUIRE(got.size() == 1);
    CHECK(got[0].slot == 1 + 4 * 12 + 4 * two.surface(got[0].facet - 12));
    CHECK(got[0].facet >= 24);
    CHECK(got[0].material == 5);
    // Ball on the edge of a box: one contact, on the edge.
    got.clear();
    w.for_each_contact(Vec3(3.05, 1.05, 0.5), 0.1, collect);
    REQUIRE(got.size() == 1);
    CHECK(got[0].point.isApprox(Vec3(3, 1, 0.5)));
    CHECK(got[0].overlap == Approx(0.1 - std::sqrt(0.005)));
    CHECK_THROWS_AS(w.add_plane(Vec3(0, 0, 0), Vec3(0, 0, 0), 0), mw::InputError);
}

TEST_CASE("StaticWalls grid lookup equals a brute-force test of every patch", "[geometry][walls]") {
    // 8 x 8 x 2 boxes of assorted sizes: 128 patches, 1536 triangles.
    std::vector<Real> v;
    std::vector<Triangle> t;
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<Real> unit(0, 1);
    for (int i = 0; i < 8; ++i) {
        for (int j = 0; j < 8; ++j) {
            for (int k = 0; k < 2; ++k) {
                const Real x = i * 0.1, y = j * 0.1, z = k * 0.1;
                const SurfaceMesh b =
                    mw::test::box_mesh(x, x + 0.02 + 0.06 * unit(rng), y,
                                       y + 0.02 + 0.06 * unit(rng), z, z + 0.02 + 0.06 * unit(rng));
                const int base = static_cast<int>(v.size() / 3);
                v.insert(v.end(), b.vertices().begin(), b.vertices().end());
                for (auto tri : b.triangles()) {
                    for (int& q : tri) q += base;
                    t.push_back(tri);
                }
            }
        }
    }
    const SurfaceMesh boxes(std::move(v), std::move(t));
    REQUIRE(boxes.n_patches() == 128);
    StaticWalls w;
    w.add_mesh(boxes, 0);
    int with_contacts = 0, multi = 0;
    for (int q = 0; q < 5000; ++q) {
        const Vec3 c(-0.05 + 0.9 * unit(rng), -0.05 + 0.9 * unit(rng), -0.05 + 0.3 * unit(rng));
        const Real r = 0.005 + 0.05 * unit(rng);
        std::vector<WallContact> got;
        w.for_each_contact(c, r, [&](const WallContact& wc) { got.push_back(wc); });
        std::vector<std::pair<int, int>> expect; // (slot, facet)
        std::array<SurfaceContact, max_contacts_per_patch> found;
        for (int p = 0; p < boxes.n_patches(); ++p) {
            const int n = surface_contacts(boxes, boxes.patch_triangles(p), c, r, found);
            for (int k = 0; k < n; ++k) expect.emplace_back(found[k].key, found[k].triangle);
        }
        REQUIRE(got.size() == expect.size());
        for (std::size_t k = 0; k < got.size(); ++k) {
            CHECK(got[k].slot == expect[k].first);
            CHECK(got[k].facet == expect[k].second);
        }
        with_contacts += got.empty() ? 0 : 1;
        multi += got.size() > 1 ? 1 : 0;
    }
    CHECK(with_contacts > 1000);
    CHECK(multi > 100);
}
