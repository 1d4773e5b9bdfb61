// Glue between the wear cycle of `sim` and the PETSc/TAO solver of `optimise`: translates a
// WearProblem into a 2D (one axial cell) or 3D profile update and back.
#include "profile_solver.hpp"

#include "millwear/core/error.hpp"
#include "millwear/optimise/solve.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>

namespace mw::apps {
namespace {

optimise::Weights weights_of(const io::ObjectiveSpec& o, io::FixedNodes fixed) {
    optimise::Weights w;
    w.lambda = o.lambda;
    w.alpha = o.alpha;
    w.beta = o.beta;
    w.delta = o.delta;
    w.axial_smoothing = o.axial_smoothing;
    w.gamma = o.gamma;
    w.coplanarity = o.coplanarity;
    w.coplanarity_weight = o.coplanarity_weight;
    w.negative_wear = o.negative_wear == io::NegativeWear::penalty ? optimise::NegativeWear::penalty
                                                                   : optimise::NegativeWear::bound;
    w.conserve_volume = o.conserve_volume;
    w.fixed_nodes = fixed == io::FixedNodes::thesis ? optimise::FixedNodes::thesis
                                                    : optimise::FixedNodes::isolated;
    return w;
}

} // namespace

std::string tao_options_of(const io::ObjectiveSpec& o) {
    std::string s = o.tao_options;
    for (const auto& [k, v] : o.tao) s += fmt::format(" -{} {}", k, v);
    return s;
}

sim::WearOutcome solve_profile(const sim::WearProblem& p) {
    const liner::LifterGrid& g = *p.grid;
    const optimise::Weights w = weights_of(*p.objective, p.fixed_nodes);
    const std::string tao = tao_options_of(*p.objective);
    const int n = g.n(), m = g.m();
    // End nodes stay on or above the shell (they carry the flanks); interior nodes down to y_min.
    const std::vector<Real> floor = liner::shell_floor(g);
    optimise::SolveReport r;
    if (m == 1) { // one axial cell: the thesis' 2D forms
        optimise::Profile2D prof;
        for (int i = 0; i <= n; ++i) {
            prof.s.push_back(g.s[g.index(i, 0)]);
            prof.y.push_back(g.h[g.index(i, 0)]);
            prof.y_floor.push_back(floor[g.index(i, 0)]);
        }
        prof.length_L = p.length;
        prof.disc = g.discretisation;
        if (g.discretisation == Discretisation::radial) {
            prof.pivot_s = g.pivot_s;
            prof.pivot_h = g.pivot_h;
        }
        r = optimise::solve_2d(prof, p.volume, w, p.y_min, tao);
        std::vector<Real> h(static_cast<std::size_t>((n + 1) * 2));
        for (int i = 0; i <= n; ++i)
            for (int j = 0; j < 2; ++j) h[g.index(i, j)] = r.y_new[static_cast<std::size_t>(i)];
        r.y_new = std::move(h);
        // node i of the profile is node (i, 0) of the grid (the layout of WearOutcome)
        for (int& q : r.nodes_at_y_min) q = static_cast<int>(g.index(q, 0));
        for (int& q : r.nodes_at_floor) q = static_cast<int>(g.index(q, 0));
    } else {
        optimise::Grid3D grid;
        grid.s_nodes = g.s_nodes;
        grid.z_nodes = g.z_nodes;
        grid.y = g.h;
        grid.y_floor = floor;
        grid.disc = g.discretisation;
        if (g.discretisation == Discretisation::radial) {
            grid.pivot_s = g.pivot_s;
            grid.pivot_h = g.pivot_h;
            grid.s = g.s; // current node positions: each moves on its line to the pivot
        }
        r = optimise::solve_3d(p.comm, grid, p.volume, w, p.y_min, tao);
    }
    // Tell the user when the update could not remove what the energies predict, and why.
    if (r.sum_V > 0 && std::abs(r.sum_V_removed - r.sum_V) > 0.01 * r.sum_V) {
        int rank = 0;
        MPI_Comm_rank(p.comm == MPI_COMM_NULL ? MPI_COMM_WORLD : p.comm, &rank);
        const std::size_t nodes = m == 1 ? static_cast<std::size_t>(n + 1) : g.h.size();
        std::string why;
        if (m > 1 && w.coplanarity == optimise::Coplanarity::enforce && r.fixed_nodes > 0 &&
            r.sum_V_removed < r.sum_V)
            why = "; with coplanarity enforced a fixed node holds its neighbours (vertical grid: "
                  "y' - y = a_i + b_j, one unworn row and column of cells fix the lifter): record "
                  "longer or use more balls so every cell gets energy, or set "
                  "wear.objective.coplanarity = \"penalty\"";
        else if (r.sum_V_removed > r.sum_V && r.term_lambda + r.term_delta > r.term_volume)
            why = "; the smoothing terms outweigh the volume term (V is small for the cells: "
                  "docs/wear.md, \"lambda on the Valderrama lab lifter\")";
        if (rank == 0)
            std::fprintf(stderr,
                         "[millwear] warning: the profile update removed %.4g m^3 for the "
                         "predicted %.4g m^3 (%.1f %%): %d of %zu nodes fixed (no energy on their "
                         "cells), %zu at wear.y_min, %zu at the shell (end nodes)%s\n",
                         r.sum_V_removed, r.sum_V, 100 * r.sum_V_removed / r.sum_V, r.fixed_nodes,
                         nodes, r.nodes_at_y_min.size(), r.nodes_at_floor.size(), why.c_str());
    }
    sim::WearOutcome o;
    o.heights = std::move(r.y_new);
    o.removed = std::move(r.removed);
    o.iterations = r.iterations;
    o.s2 = r.s2;
    o.terms = {{"volume", r.term_volume},
               {"lambda", r.term_lambda},
               {"delta", r.term_delta},
               {"alpha", r.term_alpha},
               {"gamma", r.term_gamma},
               {"beta", r.term_beta},
               {"coplanarity", r.term_coplanarity}};
    o.sum_V = r.sum_V;
    o.sum_V_removed = r.sum_V_removed;
    o.max_coplanarity_residual = r.max_coplanarity_residual;
    o.converged_reason = r.converged_reason;
    o.converged = r.converged;
    o.multiplier_rounds = r.multiplier_rounds;
    o.fixed_nodes = r.fixed_nodes;
    o.nodes_at_y_min = r.nodes_at_y_min;
    return o;
}

} // namespace mw::apps
