// Reduction of a mill's recording window: power, lifter forces by angle with toe and shoulder,
// energy per facet and per cell (docs/physics.md §5). Used by the result file and the wear cycle.
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/results.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace mw::sim {
namespace {

constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();

} // namespace

Real mean_finite(std::span<const Real> v, Real* sd) {
    Real s = 0, s2 = 0;
    int n = 0;
    for (Real x : v)
        if (std::isfinite(x)) {
            s += x;
            s2 += x * x;
            ++n;
        }
    if (n == 0) {
        if (sd) *sd = nan;
        return nan;
    }
    const Real m = s / n;
    if (sd) *sd = n > 1 ? std::sqrt(std::max(0.0, (s2 - n * m * m) / (n - 1))) : 0.0;
    return m;
}

void reset_window(Ledger& L) {
    L.rec_impact.fill(0);
    L.rec_abrasion.fill(0);
    L.rec_drive_work = L.rec_torque_time = L.rec_time = 0;
    L.rec_steps = 0;
    std::fill(L.facet_impact.begin(), L.facet_impact.end(), 0.0);
    std::fill(L.facet_abrasion.begin(), L.facet_abrasion.end(), 0.0);
    std::fill(L.lifter_fn_sum.begin(), L.lifter_fn_sum.end(), 0.0);
    std::fill(L.lifter_ft_sum.begin(), L.lifter_ft_sum.end(), 0.0);
    std::fill(L.lifter_samples.begin(), L.lifter_samples.end(), 0);
    std::fill(L.lifter_contacts.begin(), L.lifter_contacts.end(), 0);
    for (Spectrum* sp : {&L.spectrum_ball_ball, &L.spectrum_ball_wall}) {
        std::fill(sp->counts.begin(), sp->counts.end(), 0);
        std::fill(sp->energy.begin(), sp->energy.end(), 0.0);
        sp->underflow = sp->overflow = 0;
    }
    L.events_ball_ball = L.events_ball_wall = 0;
}

WindowSummary summarise_window(Engine& eng, Real threshold) {
    const parallel::Comm& comm = eng.decomposition().comm();
    WindowSummary w;
    Ledger& L = eng.ledger();
    std::vector<Real> e{L.rec_torque_time, 0.0};
    for (int k = 0; k < n_contact_kinds; ++k)
        e[1] +=
            L.rec_impact[static_cast<std::size_t>(k)] + L.rec_abrasion[static_cast<std::size_t>(k)];
    comm.sum_in_place(e);
    w.window = L.rec_time;
    w.torque = w.window > 0 ? e[0] / w.window : 0.0;
    w.power = eng.walls().omega() * w.torque;
    w.power_dissipation = w.window > 0 ? e[1] / w.window : 0.0;
    const MillWalls* mill = eng.walls().mill();
    if (mill == nullptr) return w;
    const liner::MillLiner& liner = mill->liner;
    const int nl = liner.n_lifters();
    w.n_lifters = nl;

    // lifter forces: time averages per 1-degree bin of each lifter's centre angle
    w.angles.toe.assign(static_cast<std::size_t>(nl), nan);
    w.angles.shoulder.assign(static_cast<std::size_t>(nl), nan);
    if (L.n_lifters > 0) {
        w.force_normal = L.lifter_fn_sum;
        w.force_tangential = L.lifter_ft_sum;
        comm.sum_in_place(w.force_normal);
        comm.sum_in_place(w.force_tangential);
        // per contact (5.5): force sums over the summed contact counts
        std::vector<Real> contacts(L.lifter_contacts.begin(), L.lifter_contacts.end());
        comm.sum_in_place(contacts);
        w.force_normal_per_contact.resize(contacts.size());
        w.force_tangential_per_contact.resize(contacts.size());
        for (std::size_t k = 0; k < contacts.size(); ++k) {
            w.force_normal_per_contact[k] = contacts[k] > 0 ? w.force_normal[k] / contacts[k] : nan;
            w.force_tangential_per_contact[k] =
                contacts[k] > 0 ? w.force_tangential[k] / contacts[k] : nan;
        }
        const auto& cnt = L.lifter_samples; // identical on every rank
        for (std::size_t k = 0; k < cnt.size(); ++k) {
            const auto c = static_cast<Real>(cnt[k]);
            w.force_normal[k] = cnt[k] > 0 ? w.force_normal[k] / c : nan;
            w.force_tangential[k] = cnt[k] > 0 ? w.force_tangential[k] / c : nan;
        }
        // toe and shoulder from the magnitude of the lifter force (normal and tangential
        // together): the tangential push on the leading face lasts past the angle where balls
        // leave the lifter top, as on Moys' instrumented lifter
        w.force_magnitude.resize(w.force_normal.size());
        for (std::size_t k = 0; k < w.force_normal.size(); ++k)
            w.force_magnitude[k] = std::hypot(w.force_normal[k], w.force_tangential[k]);
        w.angles = lifter_angles(w.force_normal, w.force_tangential, cnt, nl, threshold,
                                 eng.walls().omega() * w.window / (2 * pi));
    }
    w.toe_mean = w.angles.toe_mean;
    w.shoulder_mean = w.angles.shoulder_mean;

    // energy per facet, per cell of each lifter, mean over lifters
    const int nf = liner.n_facets();
    if (L.facet_impact.empty() || nf == 0) return w;
    w.facet_impact = L.facet_impact;
    w.facet_abrasion = L.facet_abrasion;
    comm.sum_in_place(w.facet_impact);
    comm.sum_in_place(w.facet_abrasion);
    const liner::LifterGrid& g = liner.grid();
    w.n = g.n();
    w.m = g.m();
    if (nl == 0 || w.n <= 0 || w.m <= 0) return w;
    const std::size_t nm = static_cast<std::size_t>(w.n) * static_cast<std::size_t>(w.m);
    w.cell_impact_by_lifter.assign(static_cast<std::size_t>(nl) * nm, 0.0);
    w.cell_abrasion_by_lifter.assign(w.cell_impact_by_lifter.size(), 0.0);
    w.cell_area.assign(nm, 0.0);
    w.flank_impact_by_cell.assign(2 * static_cast<std::size_t>(w.m), 0.0);
    w.flank_abrasion_by_cell.assign(w.flank_impact_by_cell.size(), 0.0);
    for (int f = 0; f < nf; ++f) {
        const auto info = liner.facet(f);
        if (info.lifter < 0) continue;
        const auto uf = static_cast<std::size_t>(f);
        if (info.i < 0 || info.i >= w.n) {
            w.flank_impact += w.facet_impact[uf] / nl;
            w.flank_abrasion += w.facet_abrasion[uf] / nl;
            const std::size_t q =
                static_cast<std::size_t>(info.i < 0 ? 0 : w.m) + static_cast<std::size_t>(info.j);
            w.flank_impact_by_cell[q] += w.facet_impact[uf] / nl;
            w.flank_abrasion_by_cell[q] += w.facet_abrasion[uf] / nl;
            continue;
        }
        const std::size_t at = static_cast<std::size_t>(info.i) * static_cast<std::size_t>(w.m) +
                               static_cast<std::size_t>(info.j);
        const std::size_t k = static_cast<std::size_t>(info.lifter) * nm + at;
        w.cell_impact_by_lifter[k] += w.facet_impact[uf];
        w.cell_abrasion_by_lifter[k] += w.facet_abrasion[uf];
        if (info.lifter == 0) w.cell_area[at] += info.area;
    }
    w.cell_impact.assign(nm, 0.0);
    w.cell_abrasion.assign(nm, 0.0);
    for (int k = 0; k < nl; ++k)
        for (std::size_t q = 0; q < nm; ++q) {
            w.cell_impact[q] += w.cell_impact_by_lifter[static_cast<std::size_t>(k) * nm + q] / nl;
            w.cell_abrasion[q] +=
                w.cell_abrasion_by_lifter[static_cast<std::size_t>(k) * nm + q] / nl;
        }
    return w;
}

} // namespace mw::sim
