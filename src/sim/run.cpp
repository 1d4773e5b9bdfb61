#include "millwear/sim/run.hpp"

#include "millwear/core/error.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/scene.hpp"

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
        std::string where = rev_ > 0 ? fmt::format("rev {:.3f}/{:.3f}", sim_time / rev_,
                                                   total_ * dt_ / rev_)
                                     : fmt::format("step {}/{}", done, total_);
        std::fprintf(stderr, "[millwear] %s %s  t = %.5g s  %.0f steps/s  %.3g particle-steps/s  "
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
extern "C" void on_stop_signal(int sig) { g_signal = sig; }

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
    struct sigaction old_int_ {}, old_term_ {};
};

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
    const std::int64_t total_steps = scene.mill ? scene.settle_steps + scene.record_steps
                                                : scene.steps;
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
        write_checkpoint(ckpt, eng, rec, meta);
    };

    Progress progress(opt.progress && rank == 0, c.output.progress_interval, total_steps, n_total,
                      scene.mill ? scene.revolution_time : 0.0);
    progress.set_dt(eng.dt());
    double step_seconds = 0;
    if (k0 == 0) rec.sample(eng, true);
    const std::int64_t every = c.output.checkpoint_every;
    for (std::int64_t k = k0; k < total_steps; ++k) {
        if (scene.mill && k == scene.settle_steps) eng.set_recording(true);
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
                std::fprintf(stderr, "[millwear] stopped after %lld steps at step %lld; "
                             "checkpoint %s (continue with --resume)\n",
                             static_cast<long long>(opt.stop_after),
                             static_cast<long long>(k + 1), ckpt.string().c_str());
            return; // the result file is not written: the run is not finished
        }
        if (every > 0 && (k + 1) % every == 0 && k + 1 < total_steps) checkpoint(k + 1);
    }
    if (!scene.mill) eng.set_recording(true); // a generic scene's whole run is its window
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
