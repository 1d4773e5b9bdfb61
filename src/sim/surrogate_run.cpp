// The surrogate wear mode: a wear life with the cell energies of the semi-empirical model of
// thesis Ch. 9 in place of DEM windows (docs/models.md §1). No DEM scene is built.
#include "millwear/sim/surrogate_run.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/provenance.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/scene.hpp"
#include "millwear/sim/wear_life.hpp"
#include "millwear/wear/surrogate.hpp"
#include "millwear/wear/surrogate_io.hpp"
#include "millwear/wear/volumes.hpp"

#include <fmt/format.h>

#include "scene_detail.hpp"
#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

namespace mw::sim {
namespace {

/// W of a step [m^3/J]: given, time-scaled over the calibrating run's window, or calibrated on
/// the first step's energies (the rules of the DEM wear cycle, docs/physics.md §6).
Real surrogate_rate(const io::CaseSpec& c, const wear::SurrogateModel& m,
                    const liner::LifterGrid& g, const std::vector<Real>& ei,
                    const std::vector<Real>& ea, Real& calibrated) {
    const io::WearSpec& w = *c.wear;
    const wear::EnergyWeights ew{w.a_impact, w.a_abrasion};
    switch (w.scaling) {
    case io::WearScaling::rate:
        return w.rate;
    case io::WearScaling::real_time:
    case io::WearScaling::law:
        if (!(m.window > 0))
            throw InputError(w.surrogate.string(), "calibration.window_s",
                             "real time (wear.law, wear.real_time) needs the calibrating run's "
                             "recorded window (> 0)");
        return plan_step(w, g, ei, ea, m.window).rate;
    case io::WearScaling::target_area_fraction:
    case io::WearScaling::target_volume_fraction:
        if (calibrated > 0) return calibrated;
        if (g.m() == 1 && w.scaling == io::WearScaling::target_area_fraction) {
            std::vector<Real> y(g.s_nodes.size());
            for (int i = 0; i <= g.n(); ++i) y[static_cast<std::size_t>(i)] = g.h[g.index(i, 0)];
            calibrated = wear::calibrate_rate_for_area(
                g.s_nodes, y, ei, ea, ew, g.length(), w.target_fraction, static_cast<int>(w.steps));
        } else {
            calibrated = wear::calibrate_rate_for_volume(
                wear::grid_volume(g.s_nodes, g.z_nodes, g.h), ei, ea, ew, w.target_fraction,
                static_cast<int>(w.steps));
        }
        return calibrated;
    }
    return w.rate;
}

} // namespace

void run_surrogate_case(MPI_Comm parent, const io::CaseSpec& c, const RunOptions& opt) {
    const auto start = std::chrono::steady_clock::now();
    const std::string file = c.source.string();
    const parallel::Comm cm(parent);
    const MPI_Comm comm = cm.get();
    const int rank = cm.rank(), ranks = cm.size();
    if (!c.is_mill() || !c.lifters || !c.wear || c.lifters->count < 1)
        throw InputError(file, "wear.energies",
                         "the surrogate wear mode needs a mill case with [lifters] and [wear]");
    if (!opt.solver) throw InputError(file, "wear", "this program has no profile solver");
    if (opt.resume)
        throw InputError(opt.resume->string(), "--resume",
                         "a surrogate wear run writes no checkpoints (it takes seconds): run it "
                         "again from the start");
    if (opt.stop_after > 0)
        throw InputError(file, "--stop-after", "a surrogate wear run writes no checkpoints");
    const io::WearSpec& spec = *c.wear;
    const wear::SurrogateModel model = wear::read_surrogate(spec.surrogate);
    liner::MillLiner ln = build_mill_liner(c);
    const Real scale = c.mill->length / model.length;
    const Real e_imp = model.impact.energy_per_step * scale;
    const Real e_abr = model.abrasion.energy_per_step * scale;
    const std::filesystem::path out =
        opt.output.empty() ? c.source.parent_path() / c.output.file : opt.output;

    std::vector<WearStepRecord> steps;
    Real calibrated = 0;
    // the lifters' age at the start: the stored step's service hours of lifters.from
    Real start_hours = 0;
    if (c.lifters->from) {
        const std::optional<LifterSource> src = mill_lifters(c);
        if (src && src->stored) start_hours = src->stored->service_hours;
    }
    if (rank == 0) std::fprintf(stderr, "[millwear] wear: %s\n", wear_mode_text(spec).c_str());
    for (std::int64_t w = 0; w < spec.steps; ++w) {
        const liner::LifterGrid& g = ln.grid();
        wear::DivisionFeatures f;
        try {
            f = wear::division_features(g.s, g.h, g.n(), g.m());
        } catch (const std::invalid_argument& e) {
            throw RunFailure(fmt::format("surrogate wear step {}: {}", w + 1, e.what()));
        }
        WearStepRecord r;
        r.height = g.h;
        r.s = g.s;
        r.impact = wear::surrogate_energies(model.impact.fit, f, e_imp);
        r.abrasion = wear::surrogate_energies(model.abrasion.fit, f, e_abr);
        r.flank_impact.assign(2 * static_cast<std::size_t>(g.m()), 0.0); // the model has no flanks
        r.flank_abrasion.assign(2 * static_cast<std::size_t>(g.m()), 0.0);
        Real weighted = 0;
        for (std::size_t q = 0; q < r.impact.size(); ++q)
            weighted += spec.a_impact * r.impact[q] + spec.a_abrasion * r.abrasion[q];
        if (!(weighted > 0))
            throw RunFailure(fmt::format(
                "surrogate wear step {}: the model gives no energy to the lifter (energy per step "
                "{:.4g} J impact, {:.4g} J abrasion in {}; every division at or below h = 0?)",
                w + 1, e_imp, e_abr, spec.surrogate.string()));
        r.rate = surrogate_rate(c, model, g, r.impact, r.abrasion, calibrated);
        StepTime t{has_real_time(spec)
                       ? plan_step(spec, g, r.impact, r.abrasion, model.window).hours
                       : std::numeric_limits<Real>::quiet_NaN(),
                   r.rate};
        r.solves = 0;
        const WearOutcome o = solve_timed(spec, r.height, t, [&](Real rate) {
            r.rate = rate;
            r.predicted =
                wear::wear_volumes(r.impact, r.abrasion, {spec.a_impact, spec.a_abrasion}, rate);
            ++r.solves;
            WearProblem prob;
            prob.comm = comm;
            prob.grid = &g;
            prob.volume = r.predicted;
            prob.length = g.length();
            prob.y_min = spec.y_min;
            prob.objective = &spec.objective;
            prob.fixed_nodes = spec.fixed_nodes;
            return opt.solver(prob);
        });
        r.hours = t.hours;
        if (!o.converged) {
            const std::string what = fmt::format(
                "surrogate wear step {}: the profile update did not converge ({} after {} "
                "iterations, {} multiplier rounds, coplanarity residual {:.3g} m)",
                w + 1, o.converged_reason, o.iterations, o.multiplier_rounds,
                o.max_coplanarity_residual);
            if (spec.require_convergence)
                throw RunFailure(what + "; change the solver's settings ([wear.objective]) or "
                                        "take such an update anyway with "
                                        "wear.require_convergence = false");
            if (rank == 0) std::fprintf(stderr, "[millwear] warning: %s\n", what.c_str());
        }
        const std::vector<int> reached = r.take(o, spec.y_min);
        book_profile_state(g, spec, steps, start_hours, r, o);
        ln.set_heights(o.heights); // CGAL-checked; RunFailure if the worn mesh is invalid
        steps.push_back(std::move(r));
        if (rank == 0 && opt.progress)
            std::fprintf(stderr,
                         "[millwear] surrogate wear step %lld/%lld: W = %.4g m^3/J, sum V = %.4g "
                         "m^3, sum V' = %.4g m^3, %d iterations%s\n",
                         static_cast<long long>(w + 1), static_cast<long long>(spec.steps),
                         steps.back().rate, o.sum_V, o.sum_V_removed, o.iterations,
                         std::isnan(steps.back().service_hours)
                             ? ""
                             : fmt::format("; {:.6g} h (service {} h), {:.4g} % of the volume "
                                           "lost, max height {:.4g} mm",
                                           steps.back().hours,
                                           thousands(steps.back().service_hours),
                                           100 * steps.back().volume_lost_fraction,
                                           1000 * steps.back().max_height_after)
                                   .c_str());
        if (rank == 0 && !reached.empty())
            std::fprintf(stderr,
                         "[millwear] replacement criterion: %zu node(s) reached wear.y_min = %.4g "
                         "m at wear step %lld\n",
                         reached.size(), spec.y_min, static_cast<long long>(w + 1));
        if (spec.life.any() && find_life(spec.life, steps, start_hours).met()) break;
    }

    // The result: /wear/step_NNN as the DEM wear cycle writes them (without the DEM's load
    // behaviour: no power, torque, toe or shoulder), the last step's energies in /cells.
    const liner::LifterGrid& g = ln.grid();
    const auto n1 = static_cast<hsize_t>(g.n() + 1), m1 = static_cast<hsize_t>(g.m() + 1);
    const hsize_t n = n1 - 1, m = m1 - 1;
    output::H5File h5 = output::H5File::create_atomic(comm, out);
    for (std::size_t k = 0; k <= steps.size(); ++k) {
        const std::string grp = fmt::format("/wear/step_{:03}", k);
        if (k == steps.size()) {
            h5.write(grp + "/height", g.h, {n1, m1}, "m");
            h5.write(grp + "/s", g.s, {n1, m1}, "m");
            break;
        }
        const WearStepRecord& r = steps[k];
        write_step_datasets(h5, grp, r, g.n(), g.m(), {.flanks = false});
        write_update_attrs(h5, grp, r);
        h5.attr(grp, "max_coplanarity_residual_m", r.max_coplanarity_residual, "m");
    }
    write_life_attrs(h5, spec, steps, start_hours);
    h5.attr("/wear", "steps", static_cast<std::int64_t>(steps.size()));
    h5.attr("/wear", "energies", std::string("surrogate"));
    h5.attr("/wear", "surrogate", spec.surrogate.string());
    h5.attr("/wear", "impact_energy_per_step_J", e_imp, "J");
    h5.attr("/wear", "abrasion_energy_per_step_J", e_abr, "J");
    h5.write("/cells/s_nodes", g.s_nodes, {n1}, "m");
    h5.write("/cells/z_nodes", g.z_nodes, {m1}, "m");
    h5.write("/cells/height", g.h, {n1, m1}, "m");
    if (!steps.empty()) {
        h5.write("/cells/impact_energy", steps.back().impact, {n, m}, "J");
        h5.write("/cells/abrasion_energy", steps.back().abrasion, {n, m}, "J");
    }
    const double seconds =
        cm.max(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    h5.attr("/summary", "case", file);
    h5.attr("/summary", "energies", std::string("surrogate"));
    h5.attr("/summary", "wall_seconds", seconds, "s");
    h5.attr("/summary", "ranks", static_cast<std::int64_t>(ranks));
    write_provenance(h5, opt.provenance, comm);
    h5.commit();
    if (rank == 0)
        std::fprintf(stderr, "[millwear] %s\n",
                     life_line(spec, find_life(spec.life, steps, start_hours), steps).c_str());
    { // the summary on stdout; with -q the warnings alone on stderr (collective)
        const std::string summary = result_summary(comm, out, !opt.progress);
        if (rank == 0) std::fputs(summary.c_str(), opt.progress ? stdout : stderr);
    }
    if (rank == 0 && opt.progress)
        std::fprintf(stderr, "[millwear] wrote %s (%lld surrogate wear steps, %.3g s)\n",
                     out.string().c_str(), static_cast<long long>(steps.size()), seconds);
}

} // namespace mw::sim
