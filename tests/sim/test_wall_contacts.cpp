// Ball-mesh contacts through the engine (issue 24, items 1 and 2): a contact's history is keyed
// by the smooth surface it is on, so that its spring and collision event survive other contacts
// coming and going; a ball has one contact with a smooth surface (a shallow fold), two with a
// sharp groove (as two planes), and on a flat mesh of many triangles the analytic plane's.
#include "millwear/geometry/surface_mesh.hpp"
#include "millwear/geometry/walls.hpp"
#include "millwear/sim/engine.hpp"

#include <catch2/catch.hpp>
#include <mpi.h>

#include "engine_fixtures.hpp"
#include <cmath>
#include <vector>

using namespace mw;
using namespace mw::test;

namespace {

constexpr Real deg = pi / 180;

/// Appends the rectangle p0, p0 + a, p0 + a + b, p0 + b, split into na x nb cells of two
/// triangles (normal a x b), to `v` and `t`.
void add_grid(std::vector<Real>& v, std::vector<geometry::Triangle>& t, const Vec3& p0,
              const Vec3& a, const Vec3& b, int na, int nb) {
    const int base = static_cast<int>(v.size() / 3);
    for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
            const Vec3 p = p0 + a * (Real(i) / na) + b * (Real(j) / nb);
            v.insert(v.end(), {p.x(), p.y(), p.z()});
        }
    const auto id = [&](int i, int j) { return base + i * (nb + 1) + j; };
    for (int i = 0; i < na; ++i)
        for (int j = 0; j < nb; ++j) {
            t.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            t.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
        }
}

/// A valley along z, its two sides rising from the fold line x = y = 0 at `slope` [rad] to
/// x = -w and x = +w (interior angle 180 deg - 2 slope), z in [0, len], each side n x n cells of
/// two triangles, normals up (+y); the left side's triangles first.
geometry::SurfaceMesh valley(Real slope, Real w, Real len, int n) {
    std::vector<Real> v;
    for (int i = -n; i <= n; ++i)
        for (int j = 0; j <= n; ++j) {
            const Real d = w * std::abs(i) / n;
            v.insert(v.end(),
                     {(i < 0 ? -d : d) * std::cos(slope), d * std::sin(slope), len * j / n});
        }
    const auto id = [n](int i, int j) { return (i + n) * (n + 1) + j; };
    std::vector<geometry::Triangle> t;
    for (int i = -n; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            t.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
            t.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
        }
    return geometry::SurfaceMesh(std::move(v), std::move(t));
}

/// The contacts of the engine's only ball with its walls now.
std::vector<geometry::WallContact> contacts_of(const sim::Engine& eng) {
    std::vector<geometry::WallContact> out;
    const ParticleStore& p = eng.particles();
    eng.walls().for_each_contact(p.position[0], p.radius[0], eng.time(),
                                 [&](const geometry::WallContact& c) { out.push_back(c); });
    return out;
}

sim::EngineConfig one_ball_config(Real r, Real e, Real mu) {
    sim::EngineConfig cfg;
    cfg.law = steel_law(e, mu);
    cfg.dt = 0.1 * linear_scale(r); // the case default (scene.dt_fraction = 0.1)
    cfg.z_min = -0.1;
    cfg.z_max = 0.3;
    return cfg;
}

Real ball_mass(Real r) {
    return mw::ball_mass(7800.0, r);
}

} // namespace

TEST_CASE("a wall contact keeps its spring and its event while another opens and closes",
          "[engine][wall][history]") {
    // A ball rolls down a floor of 10 mm cells tilted 4 deg along x and 2 deg toward a side
    // wall 0.1 mm away, meets the wall (bouncing a few times), rolls along it past its end
    // (x = 0.12 m) and off the floor's far edge (x = 0.2 m). The wall meets the floor at a sharp
    // fold (about 90 deg) and its triangles come first. With the wall and the floor in one mesh
    // (one patch: the old keys were the contacts' places among the patch's), the floor contact must
    // keep its spring and its collision event while the wall contact opens and closes, exactly as
    // with the wall in a mesh of its own: the same trajectory bit for bit, the same collision
    // events and spectrum.
    const Real r = 0.005;
    const Vec3 a = 0.1 * Vec3(0, -std::sin(2 * deg), std::cos(2 * deg)); // toward the wall
    const Vec3 b = 0.2 * Vec3(std::cos(4 * deg), -std::sin(4 * deg), 0); // along the floor
    const int na = 10, nb = 20, nw = 12, rows = 3; // the wall: 12 of the floor's 20 columns
    std::vector<Real> fv;
    for (int i = 0; i <= na; ++i)
        for (int j = 0; j <= nb; ++j) {
            const Vec3 p = a * (Real(i) / na) + b * (Real(j) / nb);
            fv.insert(fv.end(), {p.x(), p.y(), p.z()});
        }
    const auto fid = [&](int i, int j) { return i * (nb + 1) + j; };
    std::vector<geometry::Triangle> ft;
    for (int i = 0; i < na; ++i)
        for (int j = 0; j < nb; ++j) {
            ft.push_back({fid(i, j), fid(i + 1, j + 1), fid(i + 1, j)});
            ft.push_back({fid(i, j), fid(i, j + 1), fid(i + 1, j + 1)});
        }
    // wall rows k = 0..3 above the floor's last row (row 0 is that row), 10 mm apart in y
    std::vector<Real> wv;
    for (int k = 0; k <= rows; ++k)
        for (int j = 0; j <= nw; ++j) {
            const auto q = static_cast<std::size_t>(3 * fid(na, j));
            wv.insert(wv.end(), {fv[q], fv[q + 1] + 0.01 * k, fv[q + 2]});
        }
    const auto wid = [&](int k, int j) { return k * (nw + 1) + j; };
    std::vector<geometry::Triangle> wt;
    for (int k = 0; k < rows; ++k)
        for (int j = 0; j < nw; ++j) {
            wt.push_back({wid(k, j), wid(k + 1, j + 1), wid(k, j + 1)});
            wt.push_back({wid(k, j), wid(k + 1, j), wid(k + 1, j + 1)});
        }
    // one mesh: the floor's vertices, then the wall's above its bottom row; the wall's
    // triangles first
    std::vector<Real> bv = fv;
    bv.insert(bv.end(), wv.begin() + 3 * (nw + 1), wv.end());
    const auto joined = [&](int w) {
        const int k = w / (nw + 1), j = w % (nw + 1);
        return k == 0 ? fid(na, j) : static_cast<int>(fv.size() / 3) + w - (nw + 1);
    };
    std::vector<geometry::Triangle> bt;
    for (const auto& tri : wt) bt.push_back({joined(tri[0]), joined(tri[1]), joined(tri[2])});
    bt.insert(bt.end(), ft.begin(), ft.end());
    const geometry::SurfaceMesh both(bv, bt);
    REQUIRE(both.n_patches() == 1);
    REQUIRE(both.n_surfaces() == 2); // wall and floor
    geometry::StaticWalls one, two;
    one.add_mesh(both, 0);
    two.add_mesh(geometry::SurfaceMesh(wv, wt), 0);
    two.add_mesh(geometry::SurfaceMesh(fv, ft), 0);

    sim::EngineConfig cfg = one_ball_config(r, 0.5, 0.3);
    cfg.book.spectra_e_min = 1e-15;
    const Vec3 n = a.cross(b).normalized(); // the floor's normal, up
    REQUIRE(n.y() > 0.99);
    // at rest on the floor, 0.1 mm from the wall (z = a.z())
    const Real s0 = (a.z() - r - 1e-4 - r * (1 - 2e-5) * n.z()) / a.z();
    const std::vector<sim::ParticleInit> init = {
        {s0 * a + 0.05 * b + r * (1 - 2e-5) * n, Vec3::Zero(), Vec3::Zero(), r, 0}};
    sim::Engine ea(MPI_COMM_SELF, cfg, sim::Walls(one), init);
    sim::Engine eb(MPI_COMM_SELF, cfg, sim::Walls(two), init);
    ea.set_recording(true);
    eb.set_recording(true);
    int wall_steps = 0, both_steps = 0, differ = 0;
    const int wall_facets = static_cast<int>(wt.size());
    const auto steps = static_cast<std::int64_t>(1.2 / cfg.dt);
    for (std::int64_t k = 0; k < steps; ++k) {
        ea.step();
        eb.step();
        const auto ca = contacts_of(ea);
        int on_wall = 0;
        for (const auto& c : ca) on_wall += c.facet < wall_facets ? 1 : 0;
        wall_steps += on_wall;
        both_steps += on_wall > 0 && ca.size() == 2 ? 1 : 0;
        const ParticleStore &pa = ea.particles(), &pb = eb.particles();
        differ += pa.position[0] == pb.position[0] && pa.velocity[0] == pb.velocity[0] &&
                          pa.omega[0] == pb.omega[0]
                      ? 0
                      : 1;
    }
    INFO("steps on the wall " << wall_steps << ", with the floor too " << both_steps);
    CHECK(wall_steps > 1000);                    // the wall contact opened and closed ...
    CHECK(both_steps > 1000);                    // ... while the ball was on the floor
    CHECK(ea.particles().position[0].x() > 0.2); // it rolled off the floor
    CHECK(differ == 0);
    const sim::Ledger &la = ea.ledger(), &lb = eb.ledger();
    CHECK(la.events_ball_wall >= 2);
    CHECK(la.events_ball_wall == lb.events_ball_wall);
    CHECK(la.spectrum_ball_wall.counts == lb.spectrum_ball_wall.counts);
    CHECK(la.spectrum_ball_wall.energy == lb.spectrum_ball_wall.energy);
}

TEST_CASE("a ball resting in a 176 deg fold has the overlap of one contact",
          "[engine][wall][smooth]") {
    // m g / k_n within 1 %: one contact of the nearest point, not two of half the overlap
    const Real r = 0.005;
    const geometry::SurfaceMesh m = valley(2 * deg, 0.05, 0.2, 10);
    REQUIRE(m.n_surfaces() == 1);
    geometry::StaticWalls w;
    w.add_mesh(m, 0);
    sim::Engine eng(MPI_COMM_SELF, one_ball_config(r, 0.5, 0.3), sim::Walls(w),
                    {{Vec3(1e-4, 1.001 * r, 0.1), Vec3::Zero(), Vec3::Zero(), r, 0}});
    eng.run(static_cast<std::int64_t>(0.3 / eng.dt()));
    // it rolls to and fro across the fold line (nothing damps a rolling ball): the mean
    // overlap over the next 0.1 s, one contact at every step
    Real sum = 0;
    const auto steps = static_cast<std::int64_t>(0.1 / eng.dt());
    for (std::int64_t k = 0; k < steps; ++k) {
        eng.step();
        const auto c = contacts_of(eng);
        REQUIRE(c.size() == 1);
        sum += c[0].overlap;
    }
    const Real mean = sum / static_cast<Real>(steps), expect = ball_mass(r) * 9.81 / 4.0e5;
    INFO("mean overlap " << mean << " m, m g / k_n " << expect << " m");
    CHECK(std::abs(mean - expect) < 0.01 * expect);
}

TEST_CASE("a ball resting in a 120 deg groove has the two-plane answer", "[engine][wall][smooth]") {
    // each side's overlap m g / (2 k_n cos 30 deg), as with two analytic planes
    const Real r = 0.005, slope = 30 * deg;
    const geometry::SurfaceMesh m = valley(slope, 0.05, 0.2, 10);
    REQUIRE(m.n_surfaces() == 2);
    geometry::StaticWalls mesh, planes;
    mesh.add_mesh(m, 0);
    planes.add_plane(Vec3::Zero(), Vec3(std::sin(slope), std::cos(slope), 0), 0);
    planes.add_plane(Vec3::Zero(), Vec3(-std::sin(slope), std::cos(slope), 0), 0);
    const std::vector<sim::ParticleInit> init = {
        {Vec3(1e-5, 1.01 * r / std::cos(slope), 0.1), Vec3::Zero(), Vec3::Zero(), r, 0}};
    // frictionless: the ball settles in the middle, the one answer
    sim::Engine a(MPI_COMM_SELF, one_ball_config(r, 0.5, 0.0), sim::Walls(mesh), init);
    sim::Engine b(MPI_COMM_SELF, one_ball_config(r, 0.5, 0.0), sim::Walls(planes), init);
    const auto steps = static_cast<std::int64_t>(0.3 / a.dt());
    a.run(steps);
    b.run(steps);
    const auto ca = contacts_of(a), cb = contacts_of(b);
    REQUIRE(ca.size() == 2);
    REQUIRE(cb.size() == 2);
    const Real expect = ball_mass(r) * 9.81 / (2 * 4.0e5 * std::cos(slope));
    for (int q = 0; q < 2; ++q) {
        INFO("side " << q << ": overlap " << ca[q].overlap << " m (planes " << cb[q].overlap
                     << " m), m g / (2 k_n cos 30) " << expect << " m");
        CHECK(std::abs(ca[q].overlap - expect) < 0.01 * expect);
        CHECK(std::abs(ca[q].overlap - cb[q].overlap) < 1e-6 * expect);
    }
}

TEST_CASE("a ball rolling over a flat mesh of many triangles feels the analytic plane",
          "[engine][wall][smooth]") {
    // A tilted floor of 400 triangles (5 mm cells, smaller than the ball) against the same
    // plane as an analytic wall: the same contact, force and booked energies at every step, to
    // rounding; the energy is booked once, on the facet that holds the contact point.
    const Real r = 0.005, tilt = 5 * deg;
    std::vector<Real> v;
    std::vector<geometry::Triangle> t;
    const Vec3 along(std::cos(tilt), -std::sin(tilt), 0), n(std::sin(tilt), std::cos(tilt), 0);
    add_grid(v, t, Vec3::Zero(), Vec3(0, 0, 0.05), 0.1 * along, 10, 20);
    geometry::SurfaceMesh floor(v, t);
    REQUIRE(floor.n_surfaces() == 1);
    geometry::StaticWalls mesh, plane;
    mesh.add_mesh(floor, 0);
    plane.add_plane(Vec3::Zero(), n, 0);
    sim::EngineConfig cfg = one_ball_config(r, 0.5, 0.3);
    const std::vector<sim::ParticleInit> init = {
        {0.005 * along + Vec3(0, 0, 0.021) + 0.9995 * r * n, 0.05 * along + Vec3(0, 0, 0.03),
         Vec3(0, 0, 5), r, 0}};
    sim::Engine a(MPI_COMM_SELF, cfg, sim::Walls(mesh), init);
    sim::Engine b(MPI_COMM_SELF, cfg, sim::Walls(plane), init);
    a.set_recording(true);
    b.set_recording(true);
    Real worst_x = 0, worst_v = 0;
    int facets = 0;
    int last_facet = -1;
    const auto steps = static_cast<std::int64_t>(0.4 / cfg.dt);
    for (std::int64_t k = 0; k < steps; ++k) {
        a.step();
        b.step();
        const auto ca = contacts_of(a);
        const auto cb = contacts_of(b);
        REQUIRE(ca.size() == cb.size());
        REQUIRE(ca.size() <= 1);
        if (!ca.empty() && ca[0].facet != last_facet) {
            ++facets;
            last_facet = ca[0].facet;
        }
        worst_x = std::max(worst_x, (a.particles().position[0] - b.particles().position[0]).norm());
        worst_v = std::max(worst_v, (a.particles().velocity[0] - b.particles().velocity[0]).norm());
    }
    INFO("facets crossed " << facets << "; largest difference " << worst_x << " m, " << worst_v
                           << " m/s");
    CHECK(facets > 10);
    CHECK(a.particles().position[0].dot(along) > 0.05); // it rolled across the floor
    CHECK(worst_x < 1e-12);
    CHECK(worst_v < 1e-10);
    const auto mesh_kind = static_cast<std::size_t>(sim::kind_index(geometry::WallKind::mesh));
    const auto plane_kind = static_cast<std::size_t>(sim::kind_index(geometry::WallKind::plane));
    const sim::Ledger &la = a.ledger(), &lb = b.ledger();
    CHECK(la.rec_abrasion[mesh_kind] == Approx(lb.rec_abrasion[plane_kind]).epsilon(1e-9));
    CHECK(la.rec_impact[mesh_kind] == Approx(lb.rec_impact[plane_kind]).epsilon(1e-9));
    Real on_facets = 0;
    for (const Real e : la.facet_abrasion) on_facets += e;
    CHECK(on_facets == Approx(la.rec_abrasion[mesh_kind]).epsilon(1e-12));
}

TEST_CASE("a ball dropped into a 176 deg fold books the impact of one contact",
          "[engine][wall][smooth]") {
    // The impact energy booked in the first collision is that of the same drop onto the plane
    // of the side it lands on (within 1 %), booked once on the facets; two contacts of full
    // overlap would make it a stiffer, more damped collision.
    const Real r = 0.005;
    geometry::StaticWalls fold, plane;
    fold.add_mesh(valley(2 * deg, 0.05, 0.2, 10), 0);
    plane.add_plane(Vec3::Zero(), Vec3(-std::sin(2 * deg), std::cos(2 * deg), 0), 0);
    const std::vector<sim::ParticleInit> init = {
        {Vec3(1e-4, 1.01 * r, 0.1), Vec3(0, -0.5, 0), Vec3::Zero(), r, 0}};
    sim::EngineConfig cfg = one_ball_config(r, 0.5, 0.3);
    sim::Engine a(MPI_COMM_SELF, cfg, sim::Walls(fold), init);
    sim::Engine b(MPI_COMM_SELF, cfg, sim::Walls(plane), init);
    a.set_recording(true);
    b.set_recording(true);
    // the first collision: until the ball moves up and has left the wall
    const auto collide = [](sim::Engine& e) {
        for (int k = 0; k < 100000; ++k) {
            e.step();
            if (e.particles().velocity[0].y() > 0 && contacts_of(e).empty()) return true;
        }
        return false;
    };
    REQUIRE(collide(a));
    REQUIRE(collide(b));
    const auto mesh_kind = static_cast<std::size_t>(sim::kind_index(geometry::WallKind::mesh));
    const auto plane_kind = static_cast<std::size_t>(sim::kind_index(geometry::WallKind::plane));
    const Real ea = a.ledger().rec_impact[mesh_kind], eb = b.ledger().rec_impact[plane_kind];
    INFO("impact energy: fold " << ea << " J, plane " << eb << " J");
    REQUIRE(eb > 0);
    CHECK(std::abs(ea - eb) < 0.01 * eb);
    Real on_facets = 0;
    for (const Real e : a.ledger().facet_impact) on_facets += e;
    CHECK(on_facets == Approx(ea).epsilon(1e-12));
}
