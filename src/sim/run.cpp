#include "millwear/sim/run.hpp"

#include "millwear/core/error.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/scene.hpp"
#include "millwear/wear/volumes.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ostream>

namespace mw::sim {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string hms(double s) {
    if (!std::isfinite(s) || s < 0) return "--:--";
    const auto t = static_cast<long long>(s + 0.5);
    if (t >= 3600) return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
    return fmt::format("{:02}:{:02}", t / 60, t % 60);
}

/// Progress lines on rank 0 every `interval` wall seconds (INTERFACE.md: stderr).
class Progress {
public:
    Progress(bool on, double interval, std::int64_t total, std::int64_t n_particles,
             Real revolution_time)
        : on_(on)
        , interval_(interval)
        , total_(total)
        , n_(n_particles)
        , rev_(revolution_time) {}

    void update(std::int64_t done, Real sim_time, const char* phase) {
        if (!on_) return;
        const double el = seconds_since(t0_);
        if (el - last_ < interval_ && done < total_) return;
        last_ = el;
        const double sps = done / std::max(el, 1e-9);
        const double eta = (total_ - done) / std::max(sps, 1e-9);
        std::string where =
            rev_ > 0 ? fmt::format("rev {:.3f}/{:.3f}", sim_time / rev_, total_ * dt_ / rev_)
                     : fmt::format("step {}/{}", done, total_);
        std::fprintf(stderr,
                     "[millwear] %s %s  t = %.5g s  %.0f steps/s  %.3g particle-steps/s  "
                     "ETA %s\n",
                     phase, where.c_str(), sim_time, sps, sps * static_cast<double>(n_),
                     hms(eta).c_str());
    }
    void set_dt(Real dt) { dt_ = dt; }

private:
    bool on_;
    double interval_;
    std::int64_t total_, n_;
    Real rev_, dt_ = 0;
    Clock::time_point t0_ = Clock::now();
    double last_ = 0;
};

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_stop_signal(int sig) {
    g_signal = sig;
}

/// SIGINT and SIGTERM set a flag for the time loop (which checkpoints and stops) while the run
/// lasts; the previous handlers come back afterwards.
class StopSignals {
public:
    StopSignals() {
        g_signal = 0;
        struct sigaction sa {};
        sa.sa_handler = on_stop_signal;
        sigemptyset(&sa.sa_mask);
        sigaction(SIGINT, &sa, &old_int_);
        sigaction(SIGTERM, &sa, &old_term_);
    }
    ~StopSignals() {
        sigaction(SIGINT, &old_int_, nullptr);
        sigaction(SIGTERM, &old_term_, nullptr);
    }
    StopSignals(const StopSignals&) = delete;
    StopSignals& operator=(const StopSignals&) = delete;

private:
    struct sigaction old_int_ {
    }, old_term_{};
};

} // namespace

namespace {

/// State of the wear cycle that a checkpoint carries.
struct WearState {
    std::vector<WearStepRecord> steps; ///< completed wear steps
    Real calibrated_rate = 0;          ///< W found at the first step (target fractions)
    std::vector<Real> heights;         ///< current node heights (after the last completed step)

    std::vector<Real> pack() const {
        std::vector<Real> v{static_cast<Real>(steps.size()), calibrated_rate,
                            static_cast<Real>(heights.size())};
        v.insert(v.end(), heights.begin(), heights.end());
        for (const auto& r : steps) {
            const auto p = r.pack();
            v.insert(v.end(), p.begin(), p.end());
        }
        return v;
    }
    static WearState unpack(std::span<const Real> v) {
        WearState w;
        if (v.size() < 3) return w;
        const auto n = static_cast<std::size_t>(v[0]);
        w.calibrated_rate = v[1];
        const auto nh = static_cast<std::size_t>(v[2]);
        w.heights.assign(v.begin() + 3, v.begin() + 3 + static_cast<std::ptrdiff_t>(nh));
        std::size_t at = 3 + nh;
        for (std::size_t k = 0; k < n; ++k) w.steps.push_back(WearStepRecord::unpack(v, at));
        return w;
    }
};

/// W of this wear step [m^3/J] (PHYSICS.md §6): given, time-scaled, or calibrated once on the
/// first step's energies so that the planned steps remove the target fraction.
Real wear_rate(const io::CaseSpec& c, const liner::LifterGrid& g, const WindowSummary& w,
               WearState& st) {
    const io::WearSpec& spec = *c.wear;
    const wear::EnergyWeights ew{spec.a_impact, spec.a_abrasion};
    switch (spec.scaling) {
    case io::WearScaling::rate:
        return spec.rate;
    case io::WearScaling::real_time:
        return wear::time_scaled_rate(spec.rate_real, spec.real_time, w.window);
    case io::WearScaling::target_area_fraction:
    case io::WearScaling::target_volume_fraction:
        if (st.calibrated_rate > 0) return st.calibrated_rate;
        if (g.m() == 1 && spec.scaling == io::WearScaling::target_area_fraction) {
            std::vector<Real> y(g.s_nodes.size());
            for (int i = 0; i <= g.n(); ++i) y[static_cast<std::size_t>(i)] = g.h[g.index(i, 0)];
            st.calibrated_rate = wear::calibrate_rate_for_area(
                g.s_nodes, y, w.cell_impact, w.cell_abrasion, ew, g.length(), spec.target_fraction,
                static_cast<int>(spec.steps));
        } else {
            st.calibrated_rate = wear::calibrate_rate_for_volume(
                wear::grid_volume(g.s_nodes, g.z_nodes, g.h), w.cell_impact, w.cell_abrasion, ew,
                spec.target_fraction, static_cast<int>(spec.steps));
        }
        return st.calibrated_rate;
    }
    return spec.rate;
}

void write_wear(output::H5File& f, const WearState& st, const liner::LifterGrid& g) {
    const auto n1 = static_cast<hsize_t>(g.n() + 1), m1 = static_cast<hsize_t>(g.m() + 1);
    const auto n = n1 - 1, m = m1 - 1;
    for (std::size_t k = 0; k <= st.steps.size(); ++k) {
        const std::string grp = fmt::format("/wear/step_{:03}", k);
        if (k == st.steps.size()) { // heights after the last step
            f.write(grp + "/height", g.h, {n1, m1}, "m");
            f.write(grp + "/s", g.s, {n1, m1}, "m");
            break;
        }
        const WearStepRecord& r = st.steps[k];
        f.write(grp + "/height", r.height, {n1, m1}, "m");
        f.write(grp + "/s", r.s, {n1, m1}, "m");
        f.write(grp + "/impact_energy", r.impact, {n, m}, "J");
        f.write(grp + "/abrasion_energy", r.abrasion, {n, m}, "J");
        f.write(grp + "/predicted_volume", r.predicted, {n, m}, "m^3");
        f.write(grp + "/removed_volume", r.removed, {n, m}, "m^3");
        f.attr(grp, "power_W", r.power, "W");
        f.attr(grp, "torque_Nm", r.torque, "N m");
        f.attr(grp, "toe_deg", r.toe, "deg");
        f.attr(grp, "shoulder_deg", r.shoulder, "deg");
        f.attr(grp, "rate_m3_per_J", r.rate, "m^3/J");
        f.attr(grp, "iterations", static_cast<std::int64_t>(r.iterations));
        f.attr(grp, "objective_S2", r.s2);
        f.attr(grp, "max_coplanarity_residual_m", r.max_coplanarity_residual, "m");
        f.attr(grp, "nodes_at_y_min", r.nodes_at_y_min);
    }
    f.attr("/wear", "steps", static_cast<std::int64_t>(st.steps.size()));
}

} // namespace

void run_case(MPI_Comm comm, const io::CaseSpec& c, const RunOptions& opt) {
    int rank = 0;
    MPI_Comm_rank(comm, &rank);
    const auto setup_start = Clock::now();
    Scene scene = build_scene(c);
    const std::filesystem::path out =
        opt.output.empty() ? c.source.parent_path() / c.output.file : opt.output;

    Engine eng(comm, scene.engine, std::move(scene.walls), scene.particles);
    const std::int64_t n_total = eng.global_count();
    {
        int ranks = 1;
        MPI_Comm_size(comm, &ranks);
        const Real span = scene.engine.z_max - scene.engine.z_min;
        const Real cutoff = eng.cutoff();
        if (rank == 0 && ranks > 1 && span / ranks < cutoff)
            std::fprintf(stderr,
                         "[millwear] warning: %d slabs of %.3g m are thinner than the interaction "
                         "cutoff %.3g m; every rank then holds most balls as ghosts and the run "
                         "is slower than on fewer ranks (use at most %d)\n",
                         ranks, span / ranks, cutoff, std::max(1, static_cast<int>(span / cutoff)));
    }
    const bool wear_on = scene.mill && c.wear && c.wear->steps > 0;
    if (wear_on && !opt.solver)
        throw InputError(c.source.string(), "wear", "this program has no profile solver");
    const std::int64_t per_window = scene.settle_steps + scene.record_steps;
    const std::int64_t n_windows = wear_on ? c.wear->steps : 1;
    const std::int64_t total_steps = scene.mill ? per_window * n_windows : scene.steps;
    WearState wear;
    output::H5File file = output::H5File::create_atomic(comm, out);
    RunRecorder rec(c, scene, eng, file);
    const std::filesystem::path ckpt = checkpoint_path(out);
    CheckpointMeta meta;
    meta.case_file = c.source.string();
    std::int64_t k0 = 0;
    if (opt.resume) {
        const CheckpointMeta old = read_checkpoint(*opt.resume, eng, rec);
        k0 = old.loop_step;
        meta.e0 = old.e0;
        wear = WearState::unpack(old.extra);
        if (liner::MillLiner* lp = eng.mill_liner(); wear_on && lp && !wear.heights.empty())
            lp->set_heights(wear.heights);
        if (rank == 0 && opt.progress)
            std::fprintf(stderr, "[millwear] resumed from %s at step %lld (t = %.6g s)\n",
                         opt.resume->string().c_str(), static_cast<long long>(k0), eng.time());
    } else {
        meta.e0 = eng.energy();
    }
    const EnergyState e0 = meta.e0;
    const double setup_seconds = seconds_since(setup_start);
    StopSignals signals;
    eng.set_interrupt_flag(&g_signal);
    auto checkpoint = [&](std::int64_t done) {
        meta.loop_step = done;
        meta.extra = wear.pack();
        write_checkpoint(ckpt, eng, rec, meta);
    };
    if (!scene.mill) eng.set_recording(true); // a generic scene's whole run is its window

    // One wear step (PHYSICS.md §8): energies of the window -> V -> S^2 -> new heights.
    auto wear_step = [&](std::int64_t w) {
        const WindowSummary ws = summarise_window(eng, c.output.force_threshold);
        liner::MillLiner* lp = eng.mill_liner();
        if (lp == nullptr) throw RunFailure("wear cycle without a mill liner");
        liner::MillLiner& ln = *lp;
        const liner::LifterGrid& g = ln.grid();
        WearStepRecord r;
        r.height = g.h;
        r.s = g.s;
        r.impact = ws.cell_impact;
        r.abrasion = ws.cell_abrasion;
        Real weighted = 0;
        for (std::size_t q = 0; q < ws.cell_impact.size(); ++q)
            weighted +=
                c.wear->a_impact * ws.cell_impact[q] + c.wear->a_abrasion * ws.cell_abrasion[q];
        if (!(weighted > 0))
            throw RunFailure(fmt::format(
                "wear step {}: the recorded window booked no energy on the lifter cells, so "
                "there is nothing to wear; record longer (run.record_revolutions) or check the "
                "charge reaches the lifters",
                w + 1));
        r.rate = wear_rate(c, g, ws, wear);
        r.predicted = wear::wear_volumes(ws.cell_impact, ws.cell_abrasion,
                                         {c.wear->a_impact, c.wear->a_abrasion}, r.rate);
        WearProblem prob;
        prob.comm = comm;
        prob.grid = &g;
        prob.volume = r.predicted;
        prob.length = g.length();
        prob.y_min = c.wear->y_min;
        prob.objective = &c.wear->objective;
        const WearOutcome o = opt.solver(prob);
        r.removed = o.removed;
        r.power = ws.power;
        r.torque = ws.torque;
        r.toe = ws.toe_mean;
        r.shoulder = ws.shoulder_mean;
        r.iterations = o.iterations;
        r.s2 = o.s2;
        r.max_coplanarity_residual = o.max_coplanarity_residual;
        // the replacement criterion: nodes that reached y_min in this step (not those that
        // started there, like a profile's base nodes)
        std::vector<int> reached;
        for (int q : o.nodes_at_y_min)
            if (g.h[static_cast<std::size_t>(q)] > c.wear->y_min + 1e-9) reached.push_back(q);
        r.nodes_at_y_min = static_cast<std::int64_t>(reached.size());
        ln.set_heights(o.heights); // CGAL-checked; RunFailure if the worn mesh is invalid
        wear.steps.push_back(r);
        wear.heights = o.heights;
        if (rank == 0 && opt.progress)
            std::fprintf(stderr,
                         "[millwear] wear step %lld/%lld: W = %.4g m^3/J, sum V = %.4g "
                         "m^3, sum V' = %.4g m^3, %d iterations, power %.4g W\n",
                         static_cast<long long>(w + 1), static_cast<long long>(n_windows), r.rate,
                         o.sum_V, o.sum_V_removed, o.iterations, r.power);
        if (rank == 0 && !reached.empty()) {
            std::string when =
                c.wear->scaling == io::WearScaling::real_time
                    ? fmt::format(", about {:.4g} h of service",
                                  static_cast<Real>(w + 1) * c.wear->real_time / 3600)
                    : std::string();
            std::fprintf(stderr,
                         "[millwear] replacement criterion: %zu node(s) reached "
                         "wear.y_min = %.4g m at wear step %lld%s\n",
                         reached.size(), c.wear->y_min, static_cast<long long>(w + 1),
                         when.c_str());
        }
        if (w + 1 < n_windows) reset_window(eng.ledger()); // the last window goes to /cells
    };

    Progress progress(opt.progress && rank == 0, c.output.progress_interval, total_steps, n_total,
                      scene.mill ? scene.revolution_time : 0.0);
    progress.set_dt(eng.dt());
    double step_seconds = 0;
    if (k0 == 0) rec.sample(eng, true);
    const std::int64_t every = c.output.checkpoint_every;
    for (std::int64_t k = k0; k < total_steps; ++k) {
        const std::int64_t local = scene.mill ? k % per_window : k;
        if (scene.mill) eng.set_recording(local >= scene.settle_steps);
        const auto t0 = Clock::now();
        eng.step();
        step_seconds += seconds_since(t0);
        rec.sample(eng, false);
        progress.update(k + 1, eng.time(),
                        eng.recording() ? "record" : (scene.mill ? "settle" : "run"));
        if (eng.interrupted()) {
            checkpoint(k + 1);
            throw Interrupted(fmt::format("stopped by signal {} at step {} (t = {:.6g} s); "
                                          "checkpoint {}; continue with --resume {}",
                                          static_cast<int>(g_signal), k + 1, eng.time(),
                                          ckpt.string(), ckpt.string()));
        }
        if (opt.stop_after > 0 && k + 1 - k0 == opt.stop_after && k + 1 < total_steps) {
            checkpoint(k + 1);
            if (rank == 0)
                std::fprintf(stderr,
                             "[millwear] stopped after %lld steps at step %lld; "
                             "checkpoint %s (continue with --resume)\n",
                             static_cast<long long>(opt.stop_after), static_cast<long long>(k + 1),
                             ckpt.string().c_str());
            return; // the result file is not written: the run is not finished
        }
        if (wear_on && local + 1 == per_window) {
            wear_step(k / per_window);
            if (k + 1 < total_steps) checkpoint(k + 1); // restart at every wear-step boundary
        } else if (every > 0 && (k + 1) % every == 0 && k + 1 < total_steps) {
            checkpoint(k + 1);
        }
    }
    const EnergyState e1 = eng.energy();
    RunTotals totals;
    totals.e0 = e0;
    totals.e1 = e1;
    totals.steps = total_steps;
    totals.timed_steps = total_steps - k0;
    totals.step_seconds = comm_max(comm, step_seconds);
    totals.setup_seconds = setup_seconds;
    totals.n_particles = n_total;
    rec.finish(eng, totals);
    if (const liner::MillLiner* lp = eng.mill_liner(); wear_on && lp)
        write_wear(file, wear, lp->grid());
    file.commit();
    rec.write_companions(out);
    if (rank == 0 && opt.progress)
        std::fprintf(stderr, "[millwear] wrote %s (%.3g particle-steps/s over %lld steps)\n",
                     out.string().c_str(),
                     static_cast<double>(n_total) * static_cast<double>(totals.timed_steps) /
                         std::max(totals.step_seconds, 1e-12),
                     static_cast<long long>(totals.timed_steps));
}

} // namespace mw::sim
