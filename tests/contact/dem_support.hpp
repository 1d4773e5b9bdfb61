#pragma once
/// \file
/// A tiny two-body / sphere-on-plane DEM driver for the contact tests. It advances a real
/// ParticleStore with mw::integrate (velocity Verlet) and evaluates the real contact laws, so the
/// laws are verified through the integrator the solver uses. Kinematics follow docs/physics.md §2:
/// levers r_i n and -r_j n, v = v_j^c - v_i^c.
#include "millwear/contact/table.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/particles/store.hpp"

#include <cmath>

namespace mw::test {

inline Real sphere_mass(Real density, Real r) {
    return ball_mass(density, r);
}

/// What one step found.
struct StepInfo {
    bool in_contact = false;
    Real overlap = 0;
    contact::ContactResult result{};
    Real stored = 0;        ///< stored_energy() after the step (positions x_{n+1}) [J]
    Real stored_normal = 0; ///< its normal elastic part [J]
};

/// Two spheres (indices 0 and 1) or one sphere (index 0) and a static plane.
template <class Law> struct MiniDem {
    Law law;
    typename Law::Params params;
    ParticleStore p;
    ContactState state;
    bool touching = false; ///< in contact at the last step
    Vec3 gravity = Vec3::Zero();
    Real dt = 0;
    bool plane = false;
    Vec3 plane_point = Vec3::Zero();
    Vec3 plane_normal = Vec3::UnitY(); ///< points from the wall into the domain
    Real booked_impact = 0;            ///< over all contacts so far [J]
    Real booked_abrasion = 0;
    Real booked_quadrature = 0; ///< sum of ContactResult::d_quadrature [J]
    int contacts_started = 0;
    int contacts_ended = 0;

    /// Frame of the current positions and velocities, or overlap <= 0 when apart.
    bool frame(contact::ContactFrame& c) const {
        if (plane) {
            const Real d = (p.position[0] - plane_point).dot(plane_normal);
            c.overlap = p.radius[0] - d;
            if (c.overlap <= 0) return false;
            c.normal = -plane_normal; // ball centre toward the wall
            c.r_eff = p.radius[0];
            c.m_eff = mass_of(p, 0);
            const Vec3 vc = p.velocity[0] + p.omega[0].cross(p.radius[0] * c.normal);
            c.v_rel = -vc; // static wall
            return true;
        }
        const Vec3 d = p.position[1] - p.position[0];
        const Real dist = d.norm();
        c.overlap = p.radius[0] + p.radius[1] - dist;
        if (c.overlap <= 0) return false;
        c.normal = d / dist;
        c.r_eff = p.radius[0] * p.radius[1] / (p.radius[0] + p.radius[1]);
        c.m_eff = mass_of(p, 0) * mass_of(p, 1) / (mass_of(p, 0) + mass_of(p, 1));
        const Vec3 vi = p.velocity[0] + p.omega[0].cross(p.radius[0] * c.normal);
        const Vec3 vj = p.velocity[1] + p.omega[1].cross(-p.radius[1] * c.normal);
        c.v_rel = vj - vi;
        return true;
    }

    StepInfo step() {
        StepInfo info;
        integrate::first_half(p, dt, gravity);
        p.force.matrix().setZero();
        p.torque.matrix().setZero();
        contact::ContactFrame c{};
        if (frame(c)) {
            if (!touching) ++contacts_started;
            touching = true;
            info.in_contact = true;
            info.overlap = c.overlap;
            info.result = law.evaluate(params, c, state, dt);
            const Vec3 f = info.result.force;
            p.force[0] += f;
            p.torque[0] += (p.radius[0] * c.normal).cross(f);
            if (!plane) {
                p.force[1] -= f;
                p.torque[1] += (-p.radius[1] * c.normal).cross(-f);
            }
            booked_impact += info.result.d_impact;
            booked_abrasion += info.result.d_abrasion;
            booked_quadrature += info.result.d_quadrature;
            info.stored = law.stored_energy(params, c, state);
            info.stored_normal = law.normal_energy(params, c);
        } else if (touching) {
            ++contacts_ended;
            touching = false;
            state = ContactState{};
        }
        integrate::second_half(p, dt, gravity);
        return info;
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
