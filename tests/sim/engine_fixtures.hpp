#pragma once
// Small scenes built directly on the engine for the engine tests.
#include "millwear/sim/engine.hpp"

#include <random>
#include <vector>

namespace mw::test {

inline contact::LawConfig steel_law(Real e, Real mu, TensileMode tensile = TensileMode::clamp) {
    contact::LawConfig law;
    law.model = ContactModel::linear;
    law.tensile = tensile;
    law.k_n = 4.0e5;
    law.k_t = 3.0e5;
    law.tangential_damping_ratio = 0.75;
    law.materials = {{"steel", 7800.0, 2.0e11, 0.3}};
    law.pairs = {{mu, e}};
    return law;
}

/// Critical scale 2 sqrt(m/k_n) of a steel ball of radius r with k_n = 4e5 N/m.
inline Real linear_scale(Real r) {
    const Real m = ball_mass(7800.0, r);
    return 2 * std::sqrt(m / 4.0e5);
}

/// A closed box [0, a] x [0, b] x [0, c] of six planes.
inline geometry::StaticWalls box_walls(Real a, Real b, Real c) {
    return geometry::box_walls(Vec3::Zero(), Vec3(a, b, c), 0);
}

/// nx * ny * nz balls of radius r on a lattice of spacing `gap` * 2r inside the box, random
/// velocities of magnitude up to v, random spins.
inline std::vector<sim::ParticleInit> lattice(int nx, int ny, int nz, Real r, Real gap, Real v,
                                              unsigned seed, Real polydisperse = 0) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<Real> u(-1.0, 1.0);
    std::vector<sim::ParticleInit> out;
    const Real h = 2 * r * gap;
    for (int i = 0; i < nx; ++i)
        for (int j = 0; j < ny; ++j)
            for (int k = 0; k < nz; ++k) {
                sim::ParticleInit p;
                p.position = Vec3((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h);
                p.velocity = v * Vec3(u(rng), u(rng), u(rng));
                p.omega = (v / r) * Vec3(u(rng), u(rng), u(rng));
                p.radius = r * (1 - polydisperse * 0.5 * (1 + u(rng)));
                out.push_back(p);
            }
    return out;
}

} // namespace mw::test
