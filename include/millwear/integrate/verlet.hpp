#pragma once
/// \file
/// Velocity Verlet for translation and rotation of spheres (docs/physics.md §2; Allen & Tildesley,
/// Computer Simulation of Liquids, 2nd ed., §3.2.1). Acts on owned particles [0, n_owned) only;
/// ghosts are the halo's business. Gravity is an acceleration [m/s^2].
///
/// One step: first_half() -> zero and recompute force/torque at the new positions (the contact
/// laws see the half-step velocities) -> second_half().
#include "millwear/core/types.hpp"
#include "millwear/particles/store.hpp"

#include <cstdint>
#include <span>

namespace mw::integrate {

/// The kick factors of a store whose balls fall into a few classes (a charge's size classes): for
/// class c, hm[c] = h / m_c and hi[c] = h I_c^-1 with h = dt / 2, which the kicks otherwise
/// compute per ball from its mass (mass_of()) and radius, with the same operations: the same
/// values. cls[i] is ball i's class. With a table a kick reads two numbers of a small array
/// instead of computing a mass and two divisions per ball.
struct KickTable {
    const std::uint8_t* cls = nullptr;
    const Real* hm = nullptr;
    const Real* hi = nullptr;
};

/// A kick's factors for a ball of mass m and radius r and a half step h: h / m and h I^-1 (the
/// arithmetic every kick path gives bitwise; a KickTable holds these values per class).
struct KickFactors {
    Real hm, hi;
};
inline KickFactors kick_factors(Real h, Real m, Real r) noexcept {
    return {h / m, h * inverse_inertia(m, r)};
}

/// v += dt/2 (F/m + g); omega += dt/2 T/I; x += dt v   (uses the force and torque of the last step)
void first_half(ParticleStore& p, Real dt, const Vec3& gravity);

/// first_half() and the start of the force computation in one pass over the owned particles
/// (the state of a large charge does not fit in cache; every pass streams it from memory):
/// bitwise the same v, omega and x as first_half(); then the owned force and torque, once read,
/// are set to 0 (the step recomputes them: only the ghosts' need zeroing after this). Returns
/// true if ref.size() != 3 n_owned or some owned particle's new position x satisfies
/// |x - ref_i|^2 > limit2 (ref: interleaved reference positions [m], limit2 [m^2]), i.e.
/// neighbor::VerletList::exceeded_half_skin() with ref = reference_positions() and limit2 =
/// half_skin_limit2().
/// With a KickTable (table.cls not null) the kick takes each ball's factors from it.
bool first_half_step(ParticleStore& p, Real dt, const Vec3& gravity, std::span<const Real> ref,
                     Real limit2, const KickTable& table = {});

/// v += dt/2 (F/m + g); omega += dt/2 T/I   (with the force and torque of the new positions);
/// with a KickTable as first_half_step().
void second_half(ParticleStore& p, Real dt, const Vec3& gravity, const KickTable& table = {});

/// sum over owned of m |v|^2 / 2 + I |omega|^2 / 2 [J]
Real kinetic_energy(const ParticleStore& p);

/// sum over owned of -m g . x [J] (zero at the origin)
Real potential_energy(const ParticleStore& p, const Vec3& gravity);

} // namespace mw::integrate
