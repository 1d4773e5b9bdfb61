#pragma once
// Test inputs shared by the optimise tests: a thesis-like lifter profile and noisy wear volumes.
#include "millwear/optimise/objective.hpp"

#include <cmath>
#include <random>
#include <vector>

namespace mw::test {

/// First wave of the Lethabo double-wave lifter (mesh/lethabo/unworn.csv, s = 0..21 cm).
inline optimise::Profile2D lethabo_wave(Real length_L = 0.05) {
    const double h_cm[] = {1,    1.3, 1.45, 1.7, 2.25, 3.2,  3.9, 4.5,  4.8,  5.05, 5.15,
                           5.05, 4.8, 4.5,  3.9, 3.2,  2.25, 1.4, 0.75, 0.35, 0.1,  0};
    optimise::Profile2D p;
    for (int i = 0; i < 22; ++i) {
        p.s.push_back(0.01 * i);
        p.y.push_back(0.01 * h_cm[i]);
    }
    p.length_L = length_L;
    return p;
}

/// The whole Lethabo double-wave lifter (mesh/lethabo/unworn.csv: 43 nodes, s = 0, 1, ...,
/// 41, 42.2 cm; the valley node at s = 21 cm has h = 0, the reference line).
inline optimise::Profile2D lethabo_double_wave(Real length_L = 0.05) {
    const double h_cm[] = {1,    1.3,  1.45, 1.7, 2.25, 3.2,  3.9, 4.5,  4.8,  5.05, 5.15,
                           5.05, 4.8,  4.5,  3.9, 3.2,  2.25, 1.4, 0.75, 0.35, 0.1,  0,
                           0.1,  0.35, 0.75, 1.4, 2.25, 3.2,  3.9, 4.5,  4.8,  5.05, 5.15,
                           5.05, 4.8,  4.5,  3.9, 3.2,  2.25, 1.7, 1.45, 1.3,  1};
    optimise::Profile2D p;
    for (int i = 0; i < 43; ++i) {
        p.s.push_back(i < 42 ? 0.01 * i : 0.422);
        p.y.push_back(0.01 * h_cm[i]);
    }
    p.length_L = length_L;
    return p;
}

/// Every second node of lethabo_wave (11 nodes, 2 cm apart): a coarse grid for the 3D tests.
inline optimise::Profile2D coarse_wave(Real length_L = 0.05) {
    const auto f = lethabo_wave(length_L);
    optimise::Profile2D p;
    for (std::size_t i = 0; i < f.s.size(); i += 2) {
        p.s.push_back(f.s[i]);
        p.y.push_back(f.y[i]);
    }
    p.length_L = length_L;
    return p;
}

/// Noisy volumes: removal depth `depth` (m) times (1 + noise u), u uniform in [-1, 1], more wear
/// at the leading edge (s = 0), as in the thesis' energy maps.
inline std::vector<Real> noisy_volumes(const optimise::Profile2D& p, Real depth, Real noise,
                                       unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<Real> u(-1, 1);
    std::vector<Real> V;
    const Real w = p.s.back() - p.s.front();
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i) {
        const Real sc = 0.5 * (p.s[i] + p.s[i + 1]);
        const Real d = depth * (1.5 - (sc - p.s.front()) / w) * (1 + noise * u(rng));
        V.push_back(d * (p.s[i + 1] - p.s[i]) * p.length_L);
    }
    return V;
}

/// A 3D grid: the profile `p` repeated along z on m cells of length dz, V from `p`'s pattern with
/// an axial trend and noise.
inline optimise::Grid3D grid_from(const optimise::Profile2D& p, int m, Real dz) {
    optimise::Grid3D g;
    g.s_nodes = p.s;
    for (int j = 0; j <= m; ++j) g.z_nodes.push_back(j * dz);
    for (std::size_t i = 0; i < p.s.size(); ++i)
        for (int j = 0; j <= m; ++j) g.y.push_back(p.y[i]);
    return g;
}

inline std::vector<Real> noisy_volumes_3d(const optimise::Grid3D& g, Real depth, Real noise,
                                          unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<Real> u(-1, 1);
    const std::size_t n = g.s_nodes.size() - 1, m = g.z_nodes.size() - 1;
    const Real w = g.s_nodes.back() - g.s_nodes.front();
    const Real L = g.z_nodes.back() - g.z_nodes.front();
    std::vector<Real> V(n * m);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < m; ++j) {
            const Real sc = 0.5 * (g.s_nodes[i] + g.s_nodes[i + 1]) - g.s_nodes.front();
            const Real zc = 0.5 * (g.z_nodes[j] + g.z_nodes[j + 1]) - g.z_nodes.front();
            const Real d = depth * (1.5 - sc / w) * (0.8 + 0.4 * zc / L) * (1 + noise * u(rng));
            V[i * m + j] =
                d * (g.s_nodes[i + 1] - g.s_nodes[i]) * (g.z_nodes[j + 1] - g.z_nodes[j]);
        }
    return V;
}

} // namespace mw::test
