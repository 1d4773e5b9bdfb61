#pragma once
/// \file
/// A two-body / sphere-on-plane bed for the contact tests, run by the solver's own parts: a real
/// ParticleStore advanced by mw::integrate (velocity Verlet), the forces of the real contact
/// drivers (contact::compute_pair_forces over a one-pair list, contact::compute_wall_forces over
/// a geometry::StaticWalls plane) with their CoefTable and ContactStore. What a step found is
/// read from the drivers' tallies (the evaluated lanes and the collision events) and from the
/// contact store, so the laws are verified through the code path of a run.
#include "millwear/contact/coef_table.hpp"
#include "millwear/contact/contact_store.hpp"
#include "millwear/contact/pair_driver.hpp"
#include "millwear/contact/table.hpp"
#include "millwear/contact/wall_driver.hpp"
#include "millwear/core/scratch.hpp"
#include "millwear/geometry/walls.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/particles/store.hpp"

#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace mw::test {

inline Real sphere_mass(Real density, Real r) {
    return ball_mass(density, r);
}

/// What one step found.
struct StepInfo {
    bool in_contact = false;
    Real overlap = 0; ///< the driver's overlap of the contact [m]
    /// The driver's lane: force on ball 0, f_n = -force . n (n from ball 0 toward ball 1 or the
    /// wall), f_t = force + f_n n, the energies of the step and the Coulomb flag.
    contact::ContactResult result{};
    Real stored = 0;        ///< stored_energy() after the step (positions x_{n+1}) [J]
    Real stored_normal = 0; ///< its normal elastic part [J]
};

/// Fills `out` from lane i of an evaluated batch whose unit normal is n.
template <class Batch>
void read_lane(const Batch& b, int i, const Vec3& n, Real overlap, StepInfo& out) {
    out.in_contact = true;
    out.overlap = overlap;
    const Vec3 f(b.f[0][i], b.f[1][i], b.f[2][i]);
    out.result.force = f;
    out.result.f_n = -f.dot(n);
    out.result.f_t = f + out.result.f_n * n;
    out.result.d_impact = b.d_impact[i];
    out.result.d_abrasion = b.d_abrasion[i];
    out.result.d_quadrature = b.d_quadrature[i];
    out.result.sliding = b.sliding[i] != 0;
}

/// The pair driver's tally of a one-pair list.
struct PairProbe {
    StepInfo* step = nullptr;
    int ended_events = 0;
    Real r_sum = 0; ///< r_0 + r_1 [m]
    void batch(const contact::PairBatch& b, const LocalIndex* la, const LocalIndex* lb, int m) {
        if (m != 1 || la[0] != 0 || lb[0] != 1)
            throw std::logic_error("PairProbe: one listed pair (0, 1) expected");
        const Real dist = std::sqrt(b.d2[0]);
        read_lane(b, 0, Vec3(b.dx[0], b.dy[0], b.dz[0]) / dist, r_sum - dist, *step);
    }
    void ended(const ContactState&) { ++ended_events; }
    void done() {}
};
static_assert(contact::PairTally<PairProbe>);

/// The wall driver's tally of one ball and one plane.
struct WallProbe {
    StepInfo* step = nullptr;
    int ended_events = 0;
    bool events() const noexcept { return true; }
    void batch(const contact::WallBatch& b, const contact::WallLane* lanes, int m) {
        if (m != 1 || lanes[0].ball != 0 || lanes[0].kind != geometry::WallKind::plane)
            throw std::logic_error("WallProbe: one contact of ball 0 with the plane expected");
        read_lane(b, 0, Vec3(b.n[0][0], b.n[1][0], b.n[2][0]), b.overlap[0], *step);
    }
    void ended(const ContactState&) { ++ended_events; }
    void done() {}
};
static_assert(contact::WallTally<WallProbe>);

/// The owned ball 0 against static walls, for the wall driver.
struct OneBallWalls {
    const geometry::StaticWalls* walls;
    std::size_t size() const noexcept { return 1; }
    std::size_t ball(std::size_t) const noexcept { return 0; }
    bool sparse() const noexcept { return false; }
    template <class F> void for_each_contact(std::size_t, const Vec3& x, Real r, F&& f) const {
        walls->for_each_contact(x, r, f);
    }
};
static_assert(contact::WallSource<OneBallWalls>);

/// Two spheres (indices 0 and 1) or one sphere (index 0) and a static plane. Set the balls
/// (add_ball), dt, and for the plane `plane`, `plane_point`, `plane_normal` before the first
/// step; the drivers' tables are made then.
template <class Law> struct MiniDem {
    Law law;
    typename Law::Params params; ///< the parameters of every pair (one set of pair properties)
    contact::LawConfig cfg;      ///< as given; a material per ball is made from its first entry
    ParticleStore p;
    Vec3 gravity = Vec3::Zero();
    Real dt = 0;
    bool plane = false;
    Vec3 plane_point = Vec3::Zero();
    Vec3 plane_normal = Vec3::UnitY(); ///< points from the wall into the domain
    Real booked_impact = 0;            ///< over all contacts so far [J]
    Real booked_abrasion = 0;
    Real booked_quadrature = 0; ///< sum of ContactResult::d_quadrature [J]
    int contacts_started = 0;
    int contacts_ended = 0; ///< collision events the driver reported ended

    // the drivers' state, made at the first step
    std::optional<contact::CoefTable> coefs;
    contact::ContactStore contacts;
    neighbor::PairList pairs;
    geometry::StaticWalls walls;
    bool touching = false; ///< a lane at the last step

    /// Frame of the positions and velocities of `q` (this bed's store or a copy advanced
    /// ahead), or false when apart: the checks' own geometry (docs/physics.md §2), not used to
    /// step.
    bool frame(const ParticleStore& q, contact::ContactFrame& c) const {
        if (plane) {
            const Real d = (q.position[0] - plane_point).dot(plane_normal);
            c.overlap = q.radius[0] - d;
            if (c.overlap <= 0) return false;
            c.normal = -plane_normal; // ball centre toward the wall
            c.r_eff = q.radius[0];
            c.m_eff = mass_of(q, 0);
            c.v_rel = -(q.velocity[0] + q.omega[0].cross(q.radius[0] * c.normal));
            return true;
        }
        const Vec3 d = q.position[1] - q.position[0];
        const Real dist = d.norm();
        c.overlap = q.radius[0] + q.radius[1] - dist;
        if (c.overlap <= 0) return false;
        c.normal = d / dist;
        c.r_eff = q.radius[0] * q.radius[1] / (q.radius[0] + q.radius[1]);
        c.m_eff = mass_of(q, 0) * mass_of(q, 1) / (mass_of(q, 0) + mass_of(q, 1));
        const Vec3 vi = q.velocity[0] + q.omega[0].cross(q.radius[0] * c.normal);
        const Vec3 vj = q.velocity[1] + q.omega[1].cross(-q.radius[1] * c.normal);
        c.v_rel = vj - vi;
        return true;
    }

    /// The drivers' tables: a material per ball (the first of cfg with the ball's density; the
    /// plane is ball 0's), every pair with cfg's first pair properties, the coefficients at dt,
    /// and an empty contact history on the pair list (0, 1).
    void setup() {
        if (p.size() != (plane ? 1u : 2u) || !(dt > 0))
            throw std::logic_error("MiniDem: two balls (one with a plane) and dt > 0 first");
        contact::LawConfig c = cfg;
        c.materials.clear();
        for (std::size_t i = 0; i < p.size(); ++i) {
            contact::MaterialProps m = cfg.materials.at(0);
            m.name = "ball" + std::to_string(i);
            m.density = p.mass_per_r3[i] / (Real(4) / 3 * pi);
            c.materials.push_back(m);
        }
        c.pairs.assign(p.size() * p.size(), cfg.pairs.at(0));
        coefs.emplace(contact::make_law(c), c.materials.size(), dt, std::vector<Real>{});
        coefs->classify(p);
        pairs.clear();
        if (plane) {
            walls.add_plane(plane_point, plane_normal, 0);
        } else {
            pairs.a.push_back(0);
            pairs.b.push_back(1);
        }
        Scratch sa, sb;
        contacts.restore(HistoryList{}, pairs, p, sa, sb);
    }

    StepInfo step() {
        if (!coefs) setup();
        StepInfo info;
        integrate::first_half(p, dt, gravity);
        p.force.matrix().setZero();
        p.torque.matrix().setZero();
        int ended_now = 0;
        if (plane) {
            WallProbe probe{&info};
            contact::compute_wall_forces(law, *coefs, p, OneBallWalls{&walls}, contacts, dt, probe);
            ended_now = probe.ended_events;
        } else {
            PairProbe probe{&info, 0, p.radius[0] + p.radius[1]};
            contact::compute_pair_forces(law, *coefs, p, pairs, contacts, dt, probe);
            ended_now = probe.ended_events;
        }
        if (info.in_contact && !touching) ++contacts_started;
        // the driver reports the end of the contact once, at the first step apart
        if (ended_now != (touching && !info.in_contact ? 1 : 0))
            throw std::logic_error("MiniDem: a collision event ended out of turn");
        touching = info.in_contact;
        contacts_ended += ended_now;
        if (info.in_contact) {
            booked_impact += info.result.d_impact;
            booked_abrasion += info.result.d_abrasion;
            booked_quadrature += info.result.d_quadrature;
            contact::ContactFrame c{};
            frame(p, c); // positions x_{n+1}; the driver found the contact there
            const ContactState& st = stored_state();
            info.stored = law.stored_energy(params, c, st);
            info.stored_normal = law.normal_energy(params, c);
        }
        integrate::second_half(p, dt, gravity);
        return info;
    }

    /// The contact's state in the store (after a step in contact).
    const ContactState& stored_state() const {
        if (plane) {
            if (contacts.wall_records().size() != 1)
                throw std::logic_error("MiniDem: one wall record expected");
            return contacts.wall_records()[0].state;
        }
        const std::int32_t s = contacts.slots().slot(0);
        if (s < 0) throw std::logic_error("MiniDem: the pair is not live");
        return contacts.state(s);
    }

    Real kinetic() const { return integrate::kinetic_energy(p); }
    Real potential() const { return integrate::potential_energy(p, gravity); }
};

/// A one-material configuration with the given pair properties.
inline contact::LawConfig one_material(ContactModel model, TensileMode tensile, Real e, Real mu) {
    contact::LawConfig cfg;
    cfg.model = model;
    cfg.tensile = tensile;
    cfg.k_n = 4.0e5;
    cfg.k_t = 3.0e5;
    cfg.tangential_damping_ratio = 0.75;
    cfg.materials = {{"steel", 7800.0, 2.0e11, 0.3}};
    cfg.pairs = {{mu, e}};
    return cfg;
}

/// The law and its params for a one-material config.
template <class Law> MiniDem<Law> make_dem(const contact::LawConfig& cfg) {
    auto any = contact::make_law(cfg);
    auto& lp = std::get<std::pair<Law, contact::PairTable<typename Law::Params>>>(any);
    MiniDem<Law> d;
    d.law = lp.first;
    d.params = lp.second(0, 0);
    d.cfg = cfg;
    return d;
}

inline void add_ball(ParticleStore& p, Real r, Real density, const Vec3& x, const Vec3& v,
                     const Vec3& w = Vec3::Zero()) {
    // a material of its own for each ball: the balls of a test may differ in density
    const auto mat = static_cast<TypeId>(p.mass_per_r3.size());
    p.mass_per_r3.push_back(mass_per_r3_of(density));
    push_particle(p, static_cast<GlobalId>(p.size()), mat, r, x, v, w);
    p.n_owned = p.size();
}

} // namespace mw::test
