// Wear volumes, time scaling and calibration (docs/physics.md §6).
#include "millwear/wear/volumes.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <cmath>
#include <string>

namespace mw::wear {

namespace {

constexpr const char* kFile = "wear";

void require(bool ok, const std::string& key, const std::string& why) {
    if (!ok) throw InputError(kFile, key, why);
}

void check_energies(std::span<const Real> ei, std::span<const Real> ea) {
    require(ei.size() == ea.size(), "cells.abrasion_energy",
            fmt::format("needs one value per cell like impact_energy ({}), got {}", ei.size(),
                        ea.size()));
    for (std::size_t k = 0; k < ei.size(); ++k) {
        require(std::isfinite(ei[k]) && ei[k] >= 0, "cells.impact_energy",
                fmt::format("cell {}: must be finite and >= 0 (J), got {}", k, ei[k]));
        require(std::isfinite(ea[k]) && ea[k] >= 0, "cells.abrasion_energy",
                fmt::format("cell {}: must be finite and >= 0 (J), got {}", k, ea[k]));
    }
}

void check_weights(const EnergyWeights& w) {
    require(std::isfinite(w.a_impact) && w.a_impact >= 0, "wear.a_impact",
            fmt::format("must be finite and >= 0, got {}", w.a_impact));
    require(std::isfinite(w.a_abrasion) && w.a_abrasion >= 0, "wear.a_abrasion",
            fmt::format("must be finite and >= 0, got {}", w.a_abrasion));
}

Real total_weighted(std::span<const Real> ei, std::span<const Real> ea, const EnergyWeights& w) {
    Real e = 0;
    for (Real v : weighted_energy(ei, ea, w)) e += v;
    require(e > 0, "cells", "the weighted energy of all cells is 0: nothing to calibrate against");
    return e;
}

void check_target(Real f, int steps, const char* key) {
    require(std::isfinite(f) && f > 0 && f <= 1, key, fmt::format("must be in (0, 1], got {}", f));
    require(steps >= 1, "wear.steps", fmt::format("must be >= 1, got {}", steps));
}

} // namespace

std::vector<Real> weighted_energy(std::span<const Real> ei, std::span<const Real> ea,
                                  const EnergyWeights& w) {
    check_energies(ei, ea);
    check_weights(w);
    std::vector<Real> e(ei.size());
    for (std::size_t k = 0; k < ei.size(); ++k) e[k] = w.a_impact * ei[k] + w.a_abrasion * ea[k];
    return e;
}

std::vector<Real> with_flank_energies(std::span<const Real> cells, std::span<const Real> flanks,
                                      int n, int m) {
    require(n >= 1 && m >= 1 && cells.size() == static_cast<std::size_t>(n) * m, "cells",
            fmt::format("needs n m = {} x {} cell energies, got {}", n, m, cells.size()));
    std::vector<Real> e(cells.begin(), cells.end());
    if (flanks.empty()) return e;
    require(flanks.size() == 2 * static_cast<std::size_t>(m), "cells.flank_energy",
            fmt::format("needs 2 m = {} flank energies (leading, trailing), got {}", 2 * m,
                        flanks.size()));
    for (int j = 0; j < m; ++j) {
        const Real lead = flanks[static_cast<std::size_t>(j)];
        const Real trail = flanks[static_cast<std::size_t>(m + j)];
        require(std::isfinite(lead) && lead >= 0 && std::isfinite(trail) && trail >= 0,
                "cells.flank_energy",
                fmt::format("axial cell {}: must be finite and >= 0 (J), got {} and {}", j, lead,
                            trail));
        e[static_cast<std::size_t>(j)] += lead;
        e[static_cast<std::size_t>(n - 1) * m + j] += trail;
    }
    return e;
}

std::vector<Real> wear_volumes(std::span<const Real> ei, std::span<const Real> ea,
                               const EnergyWeights& w, Real rate_W) {
    require(std::isfinite(rate_W) && rate_W >= 0, "wear.rate",
            fmt::format("must be finite and >= 0 (m^3/J), got {}", rate_W));
    auto v = weighted_energy(ei, ea, w);
    for (Real& x : v) x *= rate_W;
    return v;
}

Real time_scaled_rate(Real W_real, Real T_real, Real T_window) {
    require(std::isfinite(W_real) && W_real > 0, "wear.rate_real",
            fmt::format("must be > 0 (m^3/J), got {}", W_real));
    require(std::isfinite(T_real) && T_real > 0, "wear.real_time",
            fmt::format("must be > 0 (s), got {}", T_real));
    require(std::isfinite(T_window) && T_window > 0, "run.record_revolutions",
            fmt::format("recorded window must be > 0 (s), got {}", T_window));
    return W_real * T_real / T_window;
}

Real profile_area(std::span<const Real> s, std::span<const Real> y) {
    require(s.size() >= 2 && y.size() == s.size(), "profile",
            fmt::format("needs >= 2 nodes with one height each, got {} s and {} y", s.size(),
                        y.size()));
    Real a = 0;
    for (std::size_t i = 0; i + 1 < s.size(); ++i) {
        require(s[i + 1] > s[i], "profile.s",
                fmt::format("must be strictly increasing at node {}", i + 1));
        a += 0.5 * (y[i] + y[i + 1]) * (s[i + 1] - s[i]);
    }
    return a;
}

Real grid_volume(std::span<const Real> sn, std::span<const Real> zn, std::span<const Real> y) {
    require(sn.size() >= 2 && zn.size() >= 2 && y.size() == sn.size() * zn.size(), "grid",
            fmt::format("needs (n+1)(m+1) = {} heights, got {}", sn.size() * zn.size(), y.size()));
    const std::size_t m1 = zn.size();
    Real v = 0;
    for (std::size_t i = 0; i + 1 < sn.size(); ++i)
        for (std::size_t j = 0; j + 1 < m1; ++j) {
            const Real ds = sn[i + 1] - sn[i], dz = zn[j + 1] - zn[j];
            require(ds > 0, "grid.s_nodes", fmt::format("must increase at node {}", i + 1));
            require(dz > 0, "grid.z_nodes", fmt::format("must increase at node {}", j + 1));
            v += 0.25 *
                 (y[i * m1 + j] + y[(i + 1) * m1 + j] + y[(i + 1) * m1 + j + 1] +
                  y[i * m1 + j + 1]) *
                 ds * dz;
        }
    return v;
}

Real calibrate_rate_for_area(std::span<const Real> s, std::span<const Real> y,
                             std::span<const Real> ei, std::span<const Real> ea,
                             const EnergyWeights& w, Real length_L, Real f, int steps) {
    check_target(f, steps, "wear.target_area_fraction");
    require(std::isfinite(length_L) && length_L > 0, "mill.length",
            fmt::format("must be > 0 (m), got {}", length_L));
    const Real a0 = profile_area(s, y);
    require(a0 > 0, "profile", fmt::format("area under the profile must be > 0, got {}", a0));
    return f * a0 * length_L / (steps * total_weighted(ei, ea, w));
}

Real calibrate_rate_for_volume(Real v0, std::span<const Real> ei, std::span<const Real> ea,
                               const EnergyWeights& w, Real f, int steps) {
    check_target(f, steps, "wear.target_volume_fraction");
    require(std::isfinite(v0) && v0 > 0, "initial_volume",
            fmt::format("must be > 0 (m^3), got {}", v0));
    return f * v0 / (steps * total_weighted(ei, ea, w));
}

} // namespace mw::wear
