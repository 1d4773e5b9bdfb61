#include "millwear/sim/run.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/engine.hpp"
#include "millwear/sim/lifters.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/scene.hpp"
#include "millwear/sim/surrogate_run.hpp"
#include "millwear/sim/wear_life.hpp"
#include "millwear/wear/volumes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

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

/// Progress lines on rank 0 every `interval` wall seconds (stderr; README "Using it").
class Progress {
public:
    /// `first`: the step the run starts from (the checkpoint's step on --resume), so that the rate
    /// counts only the steps taken by this process.
    Progress(bool on, double interval, std::int64_t first, std::int64_t total,
             std::int64_t n_particles, Real revolution_time)
        : on_(on)
        , interval_(interval)
        , first_(first)
        , total_(total)
        , n_(n_particles)
        , rev_(revolution_time) {}

    void update(std::int64_t done, Real sim_time, const char* phase) {
        if (!on_) return;
        const double el = seconds_since(t0_);
        if (el - last_ < interval_ && done < total_) return;
        last_ = el;
        const double sps = static_cast<double>(done - first_) / std::max(el, 1e-9);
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
    std::int64_t first_, total_, n_;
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
    std::vector<Real> blocks;          ///< the current window's WindowBlocks::pack()
    /// Mixed lifters: the completed steps and current heights of kinds 1, 2, ... (index K - 1;
    /// kind 0 is `steps` and `heights`). Empty for a mill of one kind.
    std::vector<std::vector<WearStepRecord>> kind_steps;
    std::vector<std::vector<Real>> kind_heights;

    /// The completed steps of kind K.
    std::span<const WearStepRecord> of_kind(int kind) const {
        return kind == 0 ? std::span<const WearStepRecord>(steps)
                         : std::span<const WearStepRecord>(
                               kind_steps[static_cast<std::size_t>(kind - 1)]);
    }

    // The step count is stored as -(n + 1) since the records carry real time (an older
    // checkpoint's count is >= 0 and its records have no real-time fields).
    std::vector<Real> pack() const {
        std::vector<Real> v{-static_cast<Real>(steps.size()) - 1, calibrated_rate,
                            static_cast<Real>(heights.size())};
        v.insert(v.end(), heights.begin(), heights.end());
        for (const auto& r : steps) {
            const auto p = r.pack();
            v.insert(v.end(), p.begin(), p.end());
        }
        v.push_back(static_cast<Real>(blocks.size()));
        v.insert(v.end(), blocks.begin(), blocks.end());
        // kinds 1, 2, ... follow the blocks (nothing for one kind: its layout is format 9's)
        if (!kind_steps.empty()) {
            v.push_back(static_cast<Real>(kind_steps.size()));
            for (std::size_t q = 0; q < kind_steps.size(); ++q) {
                v.push_back(static_cast<Real>(kind_heights[q].size()));
                v.insert(v.end(), kind_heights[q].begin(), kind_heights[q].end());
                v.push_back(static_cast<Real>(kind_steps[q].size()));
                for (const auto& r : kind_steps[q]) {
                    const auto p = r.pack();
                    v.insert(v.end(), p.begin(), p.end());
                }
            }
        }
        return v;
    }
    /// `aged`: the records carry their AgeRow and the blocks follow them (checkpoint format 9 on).
    static WearState unpack(std::span<const Real> v, bool aged) {
        WearState w;
        if (v.size() < 3) return w;
        const bool timed = v[0] < 0;
        const auto n = static_cast<std::size_t>(timed ? -v[0] - 1 : v[0]);
        w.calibrated_rate = v[1];
        const auto nh = static_cast<std::size_t>(v[2]);
        w.heights.assign(v.begin() + 3, v.begin() + 3 + static_cast<std::ptrdiff_t>(nh));
        std::size_t at = 3 + nh;
        for (std::size_t k = 0; k < n; ++k)
            w.steps.push_back(WearStepRecord::unpack(v, at, timed, aged));
        if (aged && at < v.size()) {
            const auto nb = static_cast<std::size_t>(v[at++]);
            if (at + nb > v.size()) throw std::out_of_range("wear state blocks");
            w.blocks.assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                            v.begin() + static_cast<std::ptrdiff_t>(at + nb));
            at += nb;
        }
        if (aged && at < v.size()) {
            const auto nk = static_cast<std::size_t>(v[at++]);
            w.kind_steps.resize(nk);
            w.kind_heights.resize(nk);
            for (std::size_t q = 0; q < nk; ++q) {
                if (at >= v.size()) throw std::out_of_range("wear state kinds");
                const auto nhk = static_cast<std::size_t>(v[at++]);
                if (at + nhk + 1 > v.size()) throw std::out_of_range("wear state kinds");
                w.kind_heights[q].assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                                         v.begin() + static_cast<std::ptrdiff_t>(at + nhk));
                at += nhk;
                const auto ns = static_cast<std::size_t>(v[at++]);
                for (std::size_t k = 0; k < ns; ++k)
                    w.kind_steps[q].push_back(WearStepRecord::unpack(v, at, timed, aged));
            }
        }
        return w;
    }
};

/// W of this wear step [m^3/J] (docs/physics.md §6): given, time-scaled, or calibrated once on the
/// first step's energies (of the wear cells, flanks included) so that the planned steps remove
/// the target fraction.
Real wear_rate(const io::CaseSpec& c, const liner::LifterGrid& g, const WindowSummary& w,
               std::span<const Real> e_impact, std::span<const Real> e_abrasion, WearState& st) {
    const io::WearSpec& spec = *c.wear;
    const wear::EnergyWeights ew{spec.a_impact, spec.a_abrasion};
    switch (spec.scaling) {
    case io::WearScaling::rate:
        return spec.rate;
    case io::WearScaling::real_time:
    case io::WearScaling::law:
        return plan_step(spec, g, e_impact, e_abrasion, w.window).rate;
    case io::WearScaling::target_area_fraction:
    case io::WearScaling::target_volume_fraction:
        if (st.calibrated_rate > 0) return st.calibrated_rate;
        if (g.m() == 1 && spec.scaling == io::WearScaling::target_area_fraction) {
            std::vector<Real> y(g.s_nodes.size());
            for (int i = 0; i <= g.n(); ++i) y[static_cast<std::size_t>(i)] = g.h[g.index(i, 0)];
            st.calibrated_rate =
                wear::calibrate_rate_for_area(g.s_nodes, y, e_impact, e_abrasion, ew, g.length(),
                                              spec.target_fraction, static_cast<int>(spec.steps));
        } else {
            st.calibrated_rate = wear::calibrate_rate_for_volume(
                wear::grid_volume(g.s_nodes, g.z_nodes, g.h), e_impact, e_abrasion, ew,
                spec.target_fraction, static_cast<int>(spec.steps));
        }
        return st.calibrated_rate;
    }
    return spec.rate;
}

/// A wear update that failed: the run stops at it, keeping what it computed.
struct FailedUpdate {
    std::int64_t step = 0; ///< the wear step, from 0
    std::string why;
    WearStepRecord record; ///< the failed kind's window: heights before, energies, V, W
    int kind = 0;          ///< the lifter kind whose update failed
    WearStepRecord window; ///< kind 0's window, the one /wear/step_NNN holds
    std::optional<WearOutcome> outcome; ///< the attempted update (none: the solver did not run)
};

std::string joined(const std::vector<std::string>& v, const char* sep) {
    std::string out;
    for (std::size_t q = 0; q < v.size(); ++q) {
        if (q > 0) out.append(sep);
        out.append(v[q]);
    }
    return out;
}

/// The units of the columns of /wear/step_NNN/blocks, e.g. "W, deg, ...".
std::string block_units() {
    return joined(std::vector<std::string>(kAgeUnits.begin(), kAgeUnits.end()), ", ");
}

/// One value of a wear step's row: an attribute of /wear/step_NNN and a column of the table
/// against lifter age (OUT.wear.csv, `millwear export --what wear`).
struct StepCell {
    std::string name;
    std::variant<Real, std::int64_t, std::string> value;
    std::string units; ///< of a Real ("" none)
};

/// A window's load behaviour, the row of the table against lifter age (a wear step's, or the
/// /window group of a run without [wear]): each scalar of AgeRow, `value`, with its spread over
/// the blocks, and (`value0` given) relative to that reference, then the number of blocks.
void add_age_cells(std::vector<StepCell>& c, const AgeRow& a,
                   const std::array<Real, kAgeScalars.size()>& value,
                   const std::array<Real, kAgeScalars.size()>* value0) {
    const auto add = [&c](std::string name, auto v, std::string units = {}) {
        c.push_back({std::move(name), v, std::move(units)});
    };
    // relative to the reference: the value and its spread over the reference's value
    const auto relative = [&](std::size_t s, const std::string& name) {
        if (value0 == nullptr) return;
        const Real ref = (*value0)[s];
        add(name, value[s] / ref);
        add(name + "_sd", a.sd[s] / std::abs(ref));
    };
    for (std::size_t s = 0; s < kAgeScalars.size(); ++s) {
        const std::string name = kAgeScalars[s];
        add(name, value[s], kAgeUnits[s]);
        add(name + "_sd", a.sd[s], kAgeUnits[s]);
        if (s == 0) relative(s, "power_rel");
        if (s == kAgeFitSlope) relative(s, "k"); // the thesis' k = b / b(unworn)
        if (s >= kAgeFirstEnergy) relative(s, name.substr(0, name.size() - 2) + "_rel");
    }
    add("blocks", a.blocks);
}

/// The cells as attributes of `grp`.
void write_cells(output::H5File& f, const std::string& grp, const std::vector<StepCell>& cells) {
    for (const StepCell& c : cells)
        std::visit(
            [&](const auto& v) {
                if constexpr (std::is_same_v<std::decay_t<decltype(v)>, Real>)
                    f.attr(grp, c.name, v, c.units);
                else
                    f.attr(grp, c.name, v);
            },
            c.value);
}

/// A window's blocks: GRP/blocks [B, kAgeScalars] (none where the row has no blocks).
void write_age_blocks(output::H5File& f, const std::string& grp, const AgeRow& a) {
    if (!a.per_block.empty())
        f.write(grp + "/blocks", a.per_block,
                {static_cast<hsize_t>(a.blocks), static_cast<hsize_t>(kAgeScalars.size())},
                block_units());
}

/// The attributes of /wear/step_NNN in the order of the table's columns: the step's time, its
/// load behaviour (add_age_cells(), relative to the run's first step `first`, the profile the
/// run started from), then the wear update's record (`updated`: a completed step; else
/// `failed_why`, the step whose update failed).
std::vector<StepCell> step_cells(const WearStepRecord& r, const WearStepRecord& first, bool updated,
                                 const std::string& failed_why) {
    std::vector<StepCell> c;
    const auto add = [&c](std::string name, auto v, std::string units = {}) {
        c.push_back({std::move(name), v, std::move(units)});
    };
    add("hours", r.hours, "h");
    if (updated) add("service_hours", r.service_hours, "h");
    // power, toe, shoulder and charge angle as the step's record has them (also where the
    // record has no AgeRow: a checkpoint before format 9)
    const auto values = [](const WearStepRecord& x) {
        std::array<Real, kAgeScalars.size()> v = x.age.value;
        v[0] = x.power;
        v[1] = x.toe;
        v[2] = x.shoulder;
        v[3] = x.charge_angle;
        return v;
    };
    const auto value = values(r), value0 = values(first);
    add_age_cells(c, r.age, value, &value0);
    add("torque_Nm", r.torque, "N m");
    add("rate_m3_per_J", r.rate, "m^3/J");
    if (!updated) {
        add("failed", failed_why);
        return c;
    }
    add("volume_lost_fraction", r.volume_lost_fraction);
    add("max_height_m", r.max_height_after, "m");
    add("min_thickness_m", r.min_thickness_after, "m");
    add("max_depth_m", r.max_depth, "m");
    add("solves", static_cast<std::int64_t>(r.solves));
    // the profile update of a completed step
    add("iterations", static_cast<std::int64_t>(r.iterations));
    add("objective_S2", r.s2);
    add("max_coplanarity_residual_m", r.max_coplanarity_residual, "m");
    add("nodes_at_y_min", r.nodes_at_y_min);
    add("converged", static_cast<std::int64_t>(r.converged ? 1 : 0));
    add("converged_reason", r.converged_reason);
    add("multiplier_rounds", static_cast<std::int64_t>(r.multiplier_rounds));
    add("fixed_nodes", static_cast<std::int64_t>(r.fixed_nodes));
    for (std::size_t t = 0; t < kS2Terms.size(); ++t)
        add(fmt::format("S2_{}", kS2Terms[t]), r.terms[t]);
    return c;
}

/// The rows of the table against lifter age (every completed step, then `failed`'s step): the
/// column names, step first and the volume sums last, and per row its cells by column ("" where
/// a row has none), as `millwear export --what wear` writes them.
struct WearTable {
    std::vector<std::string> columns;
    std::vector<std::vector<std::string>> rows;
};

/// A cell as `millwear export` (Python's csv module) writes it: a double in its shortest
/// round-trip form with ".0" on an integral value (Python's repr), "NaN", a string quoted when
/// it holds a comma, quote or line break.
std::string cell_text(const std::variant<Real, std::int64_t, std::string>& v) {
    if (const Real* x = std::get_if<Real>(&v)) {
        if (std::isnan(*x)) return "NaN";
        std::string t = fmt::format("{}", *x);
        if (t.find_first_of(".eni") == std::string::npos) t += ".0";
        return t;
    }
    if (const auto* i = std::get_if<std::int64_t>(&v)) return fmt::format("{}", *i);
    const std::string& t = std::get<std::string>(v);
    if (t.find_first_of(",\"\r\n") == std::string::npos) return t;
    std::string q = "\"";
    for (char ch : t) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
    return q + "\"";
}

Real volume_sum(const std::vector<Real>& v) {
    Real s = 0;
    for (Real x : v)
        if (!std::isnan(x)) s += x;
    return s;
}

WearTable wear_table(std::span<const WearStepRecord> steps, const FailedUpdate* failed) {
    WearTable t;
    std::vector<std::vector<StepCell>> cells;
    const std::size_t n = steps.size() + (failed ? 1 : 0);
    for (std::size_t k = 0; k < n; ++k) {
        const bool updated = k < steps.size();
        const WearStepRecord& r = updated ? steps[k] : failed->window;
        cells.push_back(step_cells(r, steps.empty() ? r : steps[0], updated,
                                   updated ? std::string() : failed->why));
    }
    std::vector<std::string> names;
    for (const auto& row : cells)
        for (const auto& c : row)
            if (std::find(names.begin(), names.end(), c.name) == names.end())
                names.push_back(c.name);
    t.columns = {"step"};
    t.columns.insert(t.columns.end(), names.begin(), names.end());
    t.columns.insert(t.columns.end(), {"predicted_volume_m3", "removed_volume_m3"});
    for (std::size_t k = 0; k < n; ++k) {
        const bool updated = k < steps.size();
        const WearStepRecord& r = updated ? steps[k] : failed->window;
        std::vector<std::string> row{fmt::format("{}", k + 1)};
        for (const auto& name : names) {
            const auto it = std::find_if(cells[k].begin(), cells[k].end(),
                                         [&](const StepCell& c) { return c.name == name; });
            row.push_back(it == cells[k].end() ? std::string() : cell_text(it->value));
        }
        row.push_back(cell_text(volume_sum(r.predicted)));
        row.push_back(updated ? cell_text(volume_sum(r.removed)) : std::string("NaN"));
        t.rows.push_back(std::move(row));
    }
    return t;
}

/// OUT.wear.csv (rank 0), the text `millwear export --what wear` writes from the result file:
/// written to a temporary name and renamed, so a reader never sees half a table.
void write_wear_table(const std::filesystem::path& csv, std::span<const WearStepRecord> steps,
                      const FailedUpdate* failed = nullptr) {
    const WearTable t = wear_table(steps, failed);
    const std::filesystem::path tmp = csv.string() + ".tmp";
    {
        std::ofstream out(tmp);
        // CRLF line ends, as Python's csv module (and so `millwear export`) writes them
        const auto line = [&out](const std::vector<std::string>& v) {
            out << joined(v, ",") << "\r\n";
        };
        line(t.columns);
        for (const auto& r : t.rows) line(r);
        if (!out) {
            std::fprintf(stderr, "[millwear] warning: could not write %s\n", csv.string().c_str());
            return;
        }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, csv, ec);
    if (ec)
        std::fprintf(stderr, "[millwear] warning: could not write %s (%s)\n", csv.string().c_str(),
                     ec.message().c_str());
}

/// /wear of the result file: every completed step, then the heights after the last one, or
/// (`failed`) the window of the step whose update failed, with the reason. Each step's group
/// holds its row of the table against lifter age (attributes, in the table's column order in
/// /wear `table_columns`), its blocks' values and its window's spectra.
void write_wear(output::H5File& f, const WearState& st, const liner::LifterGrid& g,
                const io::WearSpec& spec, const io::OutputSpec& out, const Bookkeeping& book,
                Real start_hours, const FailedUpdate* failed = nullptr) {
    const auto n1 = static_cast<hsize_t>(g.n() + 1), m1 = static_cast<hsize_t>(g.m() + 1);
    for (std::size_t k = 0; k <= st.steps.size(); ++k) {
        const std::string grp = fmt::format("/wear/step_{:03}", k);
        if (k == st.steps.size() && !failed) { // heights after the last step
            f.write(grp + "/height", g.h, {n1, m1}, "m");
            f.write(grp + "/s", g.s, {n1, m1}, "m");
            break;
        }
        const bool updated = k < st.steps.size();
        const WearStepRecord& r = updated ? st.steps[k] : failed->window;
        write_step_datasets(f, grp, r, g.n(), g.m(), {.updated = updated});
        write_cells(f, grp,
                    step_cells(r, st.steps.empty() ? r : st.steps[0], updated,
                               updated ? std::string() : failed->why));
        write_age_blocks(f, grp, r.age); // each block's values, columns /wear block_columns
        if (!r.age.spectra.empty()) write_spectra(f, grp + "/spectra", book, r.age.spectra);
        if (!updated) break;
    }
    f.attr("/wear", "steps", static_cast<std::int64_t>(st.steps.size()));
    if (failed) f.attr("/wear", "failed_step", failed->step + 1);
    if (failed) f.attr("/wear", "failed_kind", static_cast<std::int64_t>(failed->kind));
    f.attr("/wear", "table_columns", joined(wear_table(st.steps, failed).columns, ","));
    f.attr("/wear", "block_columns",
           joined(std::vector<std::string>(kAgeScalars.begin(), kAgeScalars.end()), ","));
    f.attr("/wear", "blocks", out.blocks);
    f.attr("/wear", "kinematics_sector_from_deg", out.kinematics_from_deg, "deg");
    f.attr("/wear", "kinematics_sector_to_deg", out.kinematics_to_deg, "deg");
    write_life_attrs(f, spec, st.steps, start_hours);
}

/// /window of a mill run without [wear]: its one recorded window's row of the table against
/// lifter age, as a wear step's (add_age_cells(), no relative columns: the run has no reference
/// profile), and its blocks (columns `block_columns`).
void write_window_row(output::H5File& f, const AgeRow& a, const io::OutputSpec& out) {
    std::vector<StepCell> c;
    add_age_cells(c, a, a.value, nullptr);
    write_cells(f, "/window", c);
    write_age_blocks(f, "/window", a);
    f.attr("/window", "block_columns",
           joined(std::vector<std::string>(kAgeScalars.begin(), kAgeScalars.end()), ","));
    f.attr("/window", "kinematics_sector_from_deg", out.kinematics_from_deg, "deg");
    f.attr("/window", "kinematics_sector_to_deg", out.kinematics_to_deg, "deg");
}

/// Collective: OUT.failed.h5 of a failed wear update (docs/robustness.md): the reason, the
/// step's window (heights before, energies, V), and the attempted update with the solver's
/// record when the solver ran.
void write_failed_update(MPI_Comm comm, const std::filesystem::path& path, const FailedUpdate& fu,
                         const liner::LifterGrid& g, std::int64_t dem_step, Real time) {
    output::H5File d = output::H5File::create_atomic(comm, path);
    const auto n1 = static_cast<hsize_t>(g.n() + 1), m1 = static_cast<hsize_t>(g.m() + 1);
    const auto n = n1 - 1, m = m1 - 1;
    d.attr("/failure", "reason", fu.why);
    d.attr("/failure", "wear_step", fu.step + 1);
    d.attr("/failure", "lifter_kind", static_cast<std::int64_t>(fu.kind));
    d.attr("/failure", "step", dem_step);
    d.attr("/failure", "time_s", time, "s");
    const WearStepRecord& r = fu.record;
    d.write("/update/height_before", r.height, {n1, m1}, "m");
    d.write("/update/s_before", r.s, {n1, m1}, "m");
    d.write("/update/impact_energy", r.impact, {n, m}, "J");
    d.write("/update/abrasion_energy", r.abrasion, {n, m}, "J");
    d.write("/update/predicted_volume", r.predicted, {n, m}, "m^3");
    d.attr("/update", "rate_m3_per_J", r.rate, "m^3/J");
    if (!fu.outcome) {
        d.commit();
        return;
    }
    const WearOutcome& o = *fu.outcome;
    if (o.heights.size() == n1 * m1) {
        d.write("/update/height_attempted", o.heights, {n1, m1}, "m");
        if (std::all_of(o.heights.begin(), o.heights.end(),
                        [](Real h) { return std::isfinite(h); })) {
            liner::LifterGrid a = g; // where the nodes would be (a radial grid moves them)
            a.set_heights(o.heights);
            d.write("/update/s_attempted", a.s, {n1, m1}, "m");
        }
    }
    if (o.removed.size() == n * m) d.write("/update/removed_volume", o.removed, {n, m}, "m^3");
    d.attr("/update", "converged", static_cast<std::int64_t>(o.converged ? 1 : 0));
    d.attr("/update", "converged_reason", o.converged_reason);
    d.attr("/update", "iterations", static_cast<std::int64_t>(o.iterations));
    d.attr("/update", "objective_S2", o.s2);
    for (const auto& [name, v] : o.terms) d.attr("/update", "term_" + name, v);
    d.attr("/update", "sum_V_m3", o.sum_V, "m^3");
    d.attr("/update", "sum_V_removed_m3", o.sum_V_removed, "m^3");
    d.attr("/update", "max_coplanarity_residual_m", o.max_coplanarity_residual, "m");
    d.attr("/update", "nodes_at_y_min", static_cast<std::int64_t>(o.nodes_at_y_min.size()));
    d.commit();
}

} // namespace

namespace {

/// Resident set size of this process [bytes] (VmRSS of /proc/self/status; 0 where absent).
double resident_bytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmRSS:", 0) == 0) return 1024.0 * std::atof(line.c_str() + 6);
    return 0.0;
}

/// Steps between the energy and ball-count checks of the time loop (also done before every
/// checkpoint and at the end). At 1,000 steps they cost well under 1 % of a step's time.
constexpr std::int64_t health_every = 1000;
/// Largest energy the balance may gain, as a fraction of the energy scale (HealthWatch).
constexpr Real energy_growth_limit = 0.5;

/// Energy-growth, NaN and lost-ball watch of the time loop (docs/robustness.md). The energy
/// balance of docs/physics.md §4, E = kinetic + potential + stored + impact + abrasion + quadrature
/// - drive work (EnergyState::total()), is constant for an exact integrator; an unstable time
/// step makes it grow without bound. The run is stopped when E - E0 > energy_growth_limit *
/// scale, where
///   scale = max(|drive work|, |impact + abrasion|, kinetic0 + stored0, M |g| L)
/// (the energy flows since the start, the initial energy of motion, and the energy of lifting
/// the whole charge, mass M, over the mill diameter or the extent L of the initial balls, at
/// least a ball diameter) [J].
/// A normal run closes its balance to about 1 % of that scale (cases/moys2001/README.md).
class HealthWatch {
public:
    HealthWatch(Engine& eng, const EnergyState& e0, const Scene& scene, const io::CaseSpec& c,
                std::int64_t n_total)
        : e0_(e0)
        , n_total_(n_total) {
        const ParticleStore& p = eng.particles();
        Real v[7] = {0,
                     std::numeric_limits<Real>::infinity(),
                     std::numeric_limits<Real>::infinity(),
                     std::numeric_limits<Real>::infinity(),
                     -std::numeric_limits<Real>::infinity(),
                     -std::numeric_limits<Real>::infinity(),
                     -std::numeric_limits<Real>::infinity()};
        Real r_max = 0;
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            v[0] += mass_of(p, i);
            r_max = std::max(r_max, p.radius[i]);
            for (int d = 0; d < 3; ++d) {
                v[1 + d] = std::min(v[1 + d], p.position[i][d]);
                v[4 + d] = std::max(v[4 + d], p.position[i][d]);
            }
        }
        const parallel::Comm& comm = eng.decomposition().comm();
        const Real mass = comm.sum(v[0]);
        Real lo[3] = {v[1], v[2], v[3]}, hi[3] = {v[4], v[5], v[6]};
        comm.min_in_place(std::span<Real>(lo));
        comm.max_in_place(std::span<Real>(hi));
        r_max = comm.max(r_max);
        Real extent = 2 * r_max; // at least a ball diameter (one ball, or balls in a plane)
        for (int d = 0; d < 3; ++d)
            if (hi[d] >= lo[d]) extent = std::max(extent, hi[d] - lo[d]);
        if (scene.mill && c.mill) extent = std::max(extent, c.mill->diameter);
        lift_ = mass * scene.engine.gravity.norm() * extent;
    }

    /// Collective: the energies now; throws RunFailure on a non-finite energy, an energy growth
    /// beyond the limit or a changed ball count.
    EnergyState check(Engine& eng) const {
        const EnergyState e = eng.energy();
        const std::int64_t count = eng.global_count();
        if (count != n_total_)
            throw RunFailure(fmt::format("{} ball(s) lost at step {} (t = {:.6g} s): {} of {} "
                                         "are left",
                                         n_total_ - count, eng.step_count(), eng.time(), count,
                                         n_total_));
        if (!std::isfinite(e.total()))
            throw RunFailure(fmt::format(
                "unstable at step {} (t = {:.6g} s): the energy is not finite (a ball's position "
                "or velocity is NaN or infinite); reduce scene.dt or scene.dt_fraction "
                "(dt = {:.4g} s)",
                eng.step_count(), eng.time(), eng.dt()));
        const Real gained = e.total() - e0_.total();
        const Real sc = scale(e);
        if (gained > energy_growth_limit * sc)
            throw RunFailure(fmt::format(
                "unstable at step {} (t = {:.6g} s): the energy balance gained {:.4g} J, {:.3g} "
                "times the energy scale {:.4g} J (limit {}); reduce scene.dt or "
                "scene.dt_fraction (dt = {:.4g} s)",
                eng.step_count(), eng.time(), gained, gained / sc, sc, energy_growth_limit,
                eng.dt()));
        return e;
    }

private:
    Real scale(const EnergyState& e) const {
        // the last term: rounding of the sums themselves, for scenes where all else is 0
        return std::max({std::abs(e.drive_work - e0_.drive_work),
                         std::abs((e.impact + e.abrasion) - (e0_.impact + e0_.abrasion)),
                         e0_.kinetic + e0_.stored, lift_,
                         1e-9 * (std::abs(e.kinetic) + std::abs(e.potential) + std::abs(e.stored)),
                         1e-300});
    }
    EnergyState e0_;
    std::int64_t n_total_;
    Real lift_ = 0;
};

/// What the failure handler found in the failing state (collective to build).
struct FailureScan {
    std::vector<Real> escaped;      ///< rows (id, x, y, z, distance from the axis) of every rank
    std::int64_t non_finite = 0;    ///< balls with a NaN or infinite position or velocity
    std::vector<std::int64_t> flag; ///< per owned ball: 1 non-finite, 2 outside the mill
};

FailureScan scan_failure(Engine& eng) {
    FailureScan f;
    const ParticleStore& p = eng.particles();
    const MillWalls* mill = eng.walls().mill();
    const EngineConfig& cfg = eng.config();
    std::vector<Real> mine;
    std::int64_t bad = 0;
    f.flag.assign(p.n_owned, 0);
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        const Vec3 x = p.position[i];
        if (!std::isfinite(x.squaredNorm()) || !std::isfinite(p.velocity[i].squaredNorm())) {
            f.flag[i] |= 1;
            ++bad;
        }
        if (mill) {
            const Real rho = std::hypot(x.x(), x.y());
            const Real rad = p.radius[i];
            if (rho > mill->liner.radius() + rad || x.z() < cfg.z_min - rad ||
                x.z() > cfg.z_max + rad) {
                f.flag[i] |= 2;
                mine.insert(mine.end(), {static_cast<Real>(p.id[i]), x.x(), x.y(), x.z(), rho});
            }
        }
    }
    const parallel::Comm& comm = eng.decomposition().comm();
    f.non_finite = comm.sum(bad);
    f.escaped = comm.all_gatherv(std::span<const Real>(mine));
    return f;
}

/// Collective: the failing state for inspection (docs/robustness.md): the balls by id with a
/// flag (1 non-finite, 2 outside the mill), the escaped rows and the reason. Not a checkpoint.
void write_failure_dump(const std::filesystem::path& path, Engine& eng, const FailureScan& f,
                        const std::string& why) {
    output::H5File d = output::H5File::create_atomic(eng.comm(), path);
    const ParticleStore& p = eng.particles();
    const std::size_t n = p.n_owned;
    const std::int64_t n_total = eng.global_count();
    const std::span<const StoreId> ids(p.id.data(), n);
    d.write_by_id("/particles/position", ids, p.position.raw().first(3 * n), 3, n_total, "m");
    d.write_by_id("/particles/velocity", ids, p.velocity.raw().first(3 * n), 3, n_total, "m/s");
    d.write_by_id("/particles/angular_velocity", ids, p.omega.raw().first(3 * n), 3, n_total,
                  "rad/s");
    d.write_by_id("/particles/radius", ids, std::span<const Real>(p.radius.data(), n), 1, n_total,
                  "m");
    d.write_by_id("/particles/flag", ids, std::span<const std::int64_t>(f.flag), 1, n_total);
    const auto rows = static_cast<hsize_t>(f.escaped.size() / 5);
    d.write("/failure/escaped", f.escaped, {rows, 5}, "id, m, m, m, m");
    d.attr("/failure", "reason", why);
    d.attr("/failure", "step", eng.step_count());
    d.attr("/failure", "time_s", eng.time(), "s");
    d.attr("/failure", "dt_s", eng.dt(), "s");
    d.attr("/failure", "non_finite_balls", f.non_finite);
    d.attr("/failure", "escaped_balls", static_cast<std::int64_t>(rows));
    d.commit();
}

} // namespace

namespace {

/// The scene of a run: the case's (this rank's part of a mill's charge), at the time step of
/// --force-dt-fraction when one is given. The scale comes first, counted before anything grows
/// with the balls: a case that cannot fit stops here (check_scale).
Scene scene_of_run(const parallel::Comm& comm, const io::CaseSpec& c, const RunOptions& opt) {
    const ScaleCheck scale = check_scale(comm.get(), c);
    if (comm.rank() == 0 && opt.progress) {
        std::istringstream lines(scale_summary(scale));
        for (std::string line; std::getline(lines, line);)
            std::fprintf(stderr, "[millwear] %s\n", line.c_str());
    }
    if (comm.rank() == 0)
        for (const auto& w : scale.plan.warnings)
            std::fprintf(stderr, "[millwear] warning: %s\n", w.c_str());
    Scene scene = build_scene(c, ScenePart{comm.rank(), comm.size()});
    if (comm.rank() == 0 && opt.progress)
        for (const std::string& note : scene.notes)
            std::fprintf(stderr, "[millwear] %s\n", note.c_str());
    if (opt.force_dt_fraction > 0) {
        // the case's own dt passed the input checks; this one is taken as given (stress tests)
        const Real dt = opt.force_dt_fraction * scene.dt_scale;
        scene.engine.dt = dt;
        if (scene.mill) {
            auto steps = [&](Real revolutions) {
                return static_cast<std::int64_t>(
                    std::llround(revolutions * scene.revolution_time / dt));
            };
            scene.steps_per_revolution = steps(1.0);
            scene.settle_steps = steps(c.run->settle_revolutions);
            scene.record_steps = steps(c.run->record_revolutions);
        } else if (c.scene.duration) {
            scene.steps = static_cast<std::int64_t>(std::ceil(*c.scene.duration / dt - 1e-9));
        }
        if (comm.rank() == 0)
            std::fprintf(stderr,
                         "[millwear] warning: --force-dt-fraction %.4g: dt = %.4g s, %s the "
                         "validated limit 0.5 of 2 sqrt(m_min/k_n) = %.4g s\n",
                         opt.force_dt_fraction, dt,
                         opt.force_dt_fraction > 0.5 ? "beyond" : "within", scene.dt_scale);
    }
    return scene;
}

/// Whether the run has a wear cycle; InputError when it has one and no profile solver.
bool has_wear_cycle(const Scene& s, const io::CaseSpec& c, const RunOptions& opt) {
    const bool on = s.mill && c.wear && c.wear->steps > 0;
    if (on && !opt.solver)
        throw InputError(c.source.string(), "wear", "this program has no profile solver");
    return on;
}

/// One run of a case, as the stages it goes through in order (run()):
///
///   set up       scene, engine, result file, the checkpoint resumed from (the constructor)
///   checkpoint   at the start of the first wear step (a mill with [wear])
///   per window   a mill runs one window per wear step (one without [wear]), a generic scene one:
///     settle       the window's settling steps, not recorded (a mill only)
///     record       the recorded steps (a generic scene: all its steps)
///     wear update  window energies -> V -> S^2 -> new heights, and the step's record (a mill
///                  with [wear]); an update that cannot be taken stops the run, keeping the
///                  result so far and the attempt (fail_update)
///     checkpoint   at every wear-step boundary
///   write        the result file and its companions
///
/// Under settle and record runs the time loop (advance()), with its policies after each step:
/// samplers, progress, health checks, periodic checkpoints and stops (signals, --stop-after).
/// A stop checkpoints and ends the run without a result file; a blow-up (fail_run) names the
/// last checkpoint and writes no result.
class CaseRun {
public:
    CaseRun(MPI_Comm world, const io::CaseSpec& c, const RunOptions& opt);
    CaseRun(const CaseRun&) = delete;
    CaseRun& operator=(const CaseRun&) = delete;

    /// Collective: every stage, in order, from where the set-up left the run.
    void run();

private:
    // ---- stages ------------------------------------------------------------------------------
    void resume_checkpoint();
    [[nodiscard]] bool settle(std::int64_t w);
    [[nodiscard]] bool record_window(std::int64_t w);
    void wear_update(std::int64_t w);
    /// wear_update of a mill of mixed lifters: one update per kind on its own lifters' energies.
    void wear_update_kinds(std::int64_t w, const WindowSummary& ws);
    // its parts, in order
    /// V and W of the step into `r`; the energies with the flanks' in e_imp, e_abr (`kind`: the
    /// grid the step's hours are planned on).
    void predict_volumes(std::int64_t w, const WindowSummary& ws, WearStepRecord& r,
                         std::vector<Real>& e_imp, std::vector<Real>& e_abr, int kind = 0);
    WearOutcome update_profile(std::int64_t w, const WearStepRecord& r, int kind = 0);
    void book_wear_step(std::int64_t w, WearStepRecord r, const WearOutcome& o);
    /// book_wear_step of kind K >= 1 of mixed lifters (no table row: /wear/step_NNN/kind_K).
    void book_kind_step(std::int64_t w, int kind, WearStepRecord r, const WearOutcome& o);
    /// Stops the run at a failed update of lifter kind `kind`; `window0` is kind 0's window of
    /// the step (that of /wear/step_NNN) when another kind failed.
    [[noreturn]] void fail_update(std::int64_t w, const WearStepRecord& r, const WearOutcome* o,
                                  const std::string& why, int kind = 0,
                                  const WearStepRecord* window0 = nullptr);
    void checkpoint();
    /// The result file; `failed`: of a run stopped at that wear update.
    void write_results(const FailedUpdate* failed = nullptr);

    // ---- the time loop under settle and record -----------------------------------------------
    /// Steps until the loop has done `until`; false when --stop-after stopped the run.
    [[nodiscard]] bool advance(std::int64_t until, const char* phase);
    /// The policies after each step; false to stop the run (--stop-after).
    [[nodiscard]] bool after_step(const char* phase);
    /// The watch at a check point; its failure goes through fail_run like the engine's.
    EnergyState watched();
    [[noreturn]] void fail_run(const std::string& why);
    void revolution_line(const EnergyState& e);
    void warn_thin_slabs() const;

    /// The window the run starts in: the one of its first step, or the one before when the run
    /// was stopped after that window's last step and before its wear update.
    std::int64_t first_window() const;
    std::int64_t window_start(std::int64_t w) const { return w * per_window_; }

    const parallel::Comm comm_;
    const io::CaseSpec& c_;
    const RunOptions& opt_;
    const Clock::time_point setup_start_ = Clock::now();
    Scene scene_;
    const bool wear_on_;
    const std::filesystem::path out_, ckpt_, dump_;
    // the engine takes the particle list and frees it once its store is built (memory:
    // docs/performance.md)
    Engine eng_;
    const std::int64_t n_total_;
    const std::int64_t per_window_, n_windows_, total_steps_;
    /// steps per revolution of a mill (0: no revolution lines)
    const std::int64_t per_rev_;
    WearState wear_;
    // A resumed run's result starts as the copy of the unfinished result file its checkpoint
    // kept, so that it holds the trajectory frames written before the checkpoint.
    const CheckpointFrames resume_frames_;
    output::H5File file_;
    RunRecorder rec_;
    CheckpointMeta meta_;
    std::int64_t k0_ = 0; ///< the loop's first step in this process (the checkpoint's on --resume)
    std::int64_t k_ = 0;  ///< steps of the run's time loop done
    // the checkpoint a failure message names: the last one written (or resumed from)
    std::optional<std::filesystem::path> good_ckpt_;
    std::int64_t good_step_ = 0;
    Real good_time_ = 0;
    EnergyState e0_;
    double setup_seconds_ = 0;
    std::optional<StopSignals> signals_;
    std::optional<HealthWatch> watch_;
    /// A tag unique to this run (its start time on rank 0) for the frames files of its
    /// checkpoints: a kill between the frames and the checkpoint leaves the previous pair intact.
    std::int64_t run_tag_ = 0;
    std::optional<Progress> progress_;
    Clock::time_point run_start_;
    std::optional<EnergyState> rev_start_; ///< energies at the last revolution line
    /// the recording blocks of the current wear step's window (the /wear table's spread)
    WindowBlocks blocks_;
    const std::filesystem::path csv_; ///< the /wear table as CSV (OUT.wear.csv)
    bool life_stop_ = false;          ///< a [wear.life] criterion ended the run
    /// Mixed lifters: each kind's age at the start of the run [h] (its stored step's service
    /// hours, 0 for a new kind); empty for one kind (scene_.liner.start_service_hours).
    std::vector<Real> kind_start_;
    Real start_hours(int kind) const {
        return kind_start_.empty() ? scene_.liner.start_service_hours
                                   : kind_start_[static_cast<std::size_t>(kind)];
    }
    double step_seconds_ = 0; ///< wall time inside Engine::step [s]
};

CaseRun::CaseRun(MPI_Comm world, const io::CaseSpec& c, const RunOptions& opt)
    : comm_(world)
    , c_(c)
    , opt_(opt)
    , scene_(scene_of_run(comm_, c, opt))
    , wear_on_(has_wear_cycle(scene_, c, opt))
    , out_(opt.output.empty() ? c.source.parent_path() / c.output.file : opt.output)
    , ckpt_(checkpoint_path(out_))
    , dump_(failure_dump_path(out_))
    , eng_(make_engine(comm_.get(), scene_))
    , n_total_(eng_.global_count())
    , per_window_(scene_.settle_steps + scene_.record_steps)
    , n_windows_(wear_on_ ? c.wear->steps : 1)
    , total_steps_(scene_.mill ? per_window_ * n_windows_ : scene_.steps)
    , per_rev_(scene_.mill ? scene_.steps_per_revolution : 0)
    , resume_frames_(opt.resume ? checkpoint_trajectory(comm_.get(), *opt.resume)
                                : CheckpointFrames{})
    , file_(resume_frames_.frames > 0
                ? output::H5File::create_atomic_from(comm_.get(), out_, resume_frames_.file)
                : output::H5File::create_atomic(comm_.get(), out_))
    , rec_(c, scene_, eng_, file_)
    , blocks_(c.output.blocks, scene_.record_steps)
    , csv_(wear_table_path(out_)) {
    if (wear_on_ && c.lifters && c.lifters->n_kinds() > 1)
        for (const LifterSource& src : kind_sources(c))
            kind_start_.push_back(src.stored ? src.stored->service_hours : 0.0);
    rec_.set_provenance(opt.provenance);
    warn_thin_slabs();
    meta_.case_file = c.source.string();
    if (opt.resume)
        resume_checkpoint();
    else
        meta_.e0 = eng_.energy();
    e0_ = meta_.e0;
    // The result file is closed until it is written (trajectory frames, the results at the
    // end) and again before each checkpoint: the steps of a run without frames hold no metadata
    // cache or MPI-IO state of it, and a checkpoint opens one HDF5 file, not two
    // (H5File::release, docs/performance.md §5). A run with frames keeps it
    // open from frame to frame: opening it for each frame would cost more than the frame.
    file_.release();
    setup_seconds_ = seconds_since(setup_start_);
    signals_.emplace();
    eng_.set_interrupt_flag(&g_signal);
    watch_.emplace(eng_, e0_, scene_, c, n_total_);
    run_tag_ = comm_.broadcast(
        static_cast<std::int64_t>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                      std::chrono::system_clock::now().time_since_epoch())
                                      .count()));
    if (!scene_.mill) eng_.set_recording(true); // a generic scene's whole run is its window
    if (wear_on_ && comm_.rank() == 0)
        std::fprintf(stderr, "[millwear] wear: %s\n", wear_mode_text(*c.wear).c_str());
    run_start_ = Clock::now();
    progress_.emplace(opt.progress && comm_.rank() == 0, c.output.progress_interval, k0_,
                      total_steps_, n_total_, scene_.mill ? scene_.revolution_time : 0.0);
    progress_->set_dt(eng_.dt());
    if (k0_ == 0) rec_.sample(eng_, true);
}

void CaseRun::warn_thin_slabs() const {
    const int ranks = comm_.size();
    const Real span = scene_.engine.z_max - scene_.engine.z_min;
    const Real cutoff = eng_.cutoff();
    if (comm_.rank() == 0 && ranks > 1 && span / ranks < cutoff)
        std::fprintf(stderr,
                     "[millwear] warning: %d slabs of %.3g m are thinner than the interaction "
                     "cutoff %.3g m; every rank then holds most balls as ghosts and the run "
                     "is slower than on fewer ranks (use at most %d)\n",
                     ranks, span / ranks, cutoff, std::max(1, static_cast<int>(span / cutoff)));
}

void CaseRun::run() {
    // the start of the first wear step is a wear-step boundary too
    if (wear_on_ && k_ == 0 && !opt_.resume) checkpoint();
    for (std::int64_t w = first_window(); w < n_windows_; ++w) {
        if (!settle(w) || !record_window(w)) return; // stopped: checkpointed, no result file
        if (!wear_on_) continue;
        wear_update(w);
        if (life_stop_) break; // the lifter's life is over: the result so far is the result
        if (k_ < total_steps_) checkpoint(); // restart at every wear-step boundary
    }
    write_results();
}

std::int64_t CaseRun::first_window() const {
    if (!scene_.mill || per_window_ <= 0) return 0;
    const std::int64_t w = std::min(k_ / per_window_, n_windows_);
    const bool update_due = wear_on_ && w > 0 && k_ % per_window_ == 0 &&
                            static_cast<std::int64_t>(wear_.steps.size()) == w - 1;
    return update_due ? w - 1 : w;
}

/// The life of a mill of mixed lifters: the first kind to meet a criterion of [wear.life]
/// (kind 0 when none meets one), and its life.
std::pair<int, LifeResult> first_kind_life(const io::WearSpec& spec, const WearState& st,
                                           std::span<const Real> starts) {
    int best = 0;
    LifeResult life = find_life(spec.life, st.of_kind(0), starts[0]);
    for (int q = 1; q <= static_cast<int>(st.kind_steps.size()); ++q) {
        LifeResult l = find_life(spec.life, st.of_kind(q), starts[static_cast<std::size_t>(q)]);
        // the first in this run's hours (the kinds may start at different ages)
        if (l.met() && (!life.met() || l.hours - starts[static_cast<std::size_t>(q)] <
                                           life.hours - starts[static_cast<std::size_t>(best)])) {
            best = q;
            life = std::move(l);
        }
    }
    return {best, life};
}

/// /wear/step_NNN/kind_K of a mill of mixed lifters (K >= 1; kind 0 is /wear/step_NNN itself):
/// each completed step's heights, energies (the mean over the lifters of kind K) and volumes,
/// its profile state, then the heights after the last step; the run's life is the first kind's.
void write_wear_kinds(output::H5File& f, const WearState& st, const liner::MillLiner& liner,
                      const io::WearSpec& spec, std::span<const Real> starts) {
    if (st.kind_steps.empty()) return;
    const liner::LifterGrid& g = liner.grid();
    const auto n1 = static_cast<hsize_t>(g.n() + 1), m1 = static_cast<hsize_t>(g.m() + 1);
    for (int q = 1; q <= static_cast<int>(st.kind_steps.size()); ++q) {
        const auto steps = st.of_kind(q);
        for (std::size_t k = 0; k <= steps.size(); ++k) {
            const std::string grp = fmt::format("/wear/step_{:03}/kind_{}", k, q);
            if (k == steps.size()) {
                f.write(grp + "/height", liner.grid(q).h, {n1, m1}, "m");
                f.write(grp + "/s", liner.grid(q).s, {n1, m1}, "m");
                break;
            }
            const WearStepRecord& r = steps[k];
            write_step_datasets(f, grp, r, liner.grid(q).n(), liner.grid(q).m());
            // the kind's profile update, named as kind 0's attributes of /wear/step_NNN (the
            // load behaviour is the mill's: kind 0's group has it)
            write_update_attrs(f, grp, r);
            f.attr(grp, "converged", static_cast<std::int64_t>(r.converged ? 1 : 0));
        }
    }
    f.attr("/wear", "kinds", static_cast<std::int64_t>(st.kind_steps.size() + 1));
    f.write("/wear/kind_start_service_hours", starts, {static_cast<hsize_t>(starts.size())}, "h");
    const auto [kind, life] = first_kind_life(spec, st, starts);
    f.attr("/wear", "life_kind", static_cast<std::int64_t>(kind));
    f.attr("/wear", "life_hours", life.hours, "h");
    f.attr("/wear", "life_criterion",
           life.met()
               ? fmt::format("lifter kind {}: {} reached {}", kind, life.criterion, life.when)
               : std::string());
    f.attr("/wear", "life_line",
           fmt::format("lifter kind {} of {}: {}", kind, st.kind_steps.size() + 1,
                       life_line(spec, life, st.of_kind(kind))));
}

// ---- set up: the checkpoint resumed from ----------------------------------------------------

void CaseRun::resume_checkpoint() {
    const CheckpointMeta old = read_checkpoint(*opt_.resume, eng_, rec_);
    meta_.resume_chain =
        rec_.resumed_from(*opt_.resume, old.resume_chain, old.step, old.time, old.written_utc);
    rec_.keep_trajectory_frames(old.trajectory_frames, resume_frames_.file.string());
    k0_ = k_ = old.loop_step;
    good_ckpt_ = *opt_.resume;
    good_step_ = k0_;
    good_time_ = eng_.time();
    meta_.e0 = old.e0;
    wear_ = WearState::unpack(old.extra, old.format_version >= 9);
    blocks_.unpack(wear_.blocks, opt_.resume->string());
    if (liner::MillLiner* lp = eng_.mill_liner(); wear_on_ && lp && !wear_.heights.empty())
        lp->set_heights(wear_.heights);
    if (liner::MillLiner* lp = eng_.mill_liner(); wear_on_ && lp)
        for (std::size_t q = 0; q < wear_.kind_heights.size(); ++q)
            if (!wear_.kind_heights[q].empty())
                lp->set_heights(static_cast<int>(q + 1), wear_.kind_heights[q]);
    if (comm_.rank() == 0 && opt_.progress)
        std::fprintf(stderr, "[millwear] resumed from %s at step %lld (t = %.6g s)\n",
                     opt_.resume->string().c_str(), static_cast<long long>(k0_), eng_.time());
    if (comm_.rank() == 0 && old.dropped_mesh_contacts > 0)
        std::fprintf(stderr,
                     "[millwear] warning: %s is a checkpoint of format 7 or older, whose lifter "
                     "and mesh contacts are keyed by their place in a list: the tangential "
                     "springs and impact sums of its %lld open lifter and mesh contacts start "
                     "afresh\n",
                     opt_.resume->string().c_str(),
                     static_cast<long long>(old.dropped_mesh_contacts));
}

// ---- settle and record ------------------------------------------------------------------------

bool CaseRun::settle(std::int64_t w) {
    if (!scene_.mill) return true;
    eng_.set_recording(false);
    return advance(window_start(w) + scene_.settle_steps, "settle");
}

bool CaseRun::record_window(std::int64_t w) {
    if (!scene_.mill) return advance(total_steps_, "run");
    eng_.set_recording(true);
    // the window's first recorded step is still to come (a run resumed inside the record has
    // the blocks of its checkpoint; one of format 8 or before has none: from here)
    if (k_ == window_start(w) + scene_.settle_steps || !blocks_.started())
        blocks_.start(eng_, rec_);
    return advance(window_start(w) + per_window_, "record");
}

bool CaseRun::advance(std::int64_t until, const char* phase) {
    while (k_ < until) {
        const auto t0 = Clock::now();
        try {
            eng_.step();
        } catch (const RunFailure& e) {
            fail_run(e.what());
        }
        step_seconds_ += seconds_since(t0);
        ++k_;
        if (!after_step(phase)) return false;
    }
    return true;
}

bool CaseRun::after_step(const char* phase) {
    rec_.sample(eng_, false);
    // the blocks of every mill window (a run without [wear]: /window), before a checkpoint of
    // this step
    if (scene_.mill && eng_.recording() && per_window_ > 0) {
        const std::int64_t w = (k_ - 1) / per_window_;
        blocks_.step(eng_, rec_, k_ - window_start(w) - scene_.settle_steps,
                     c_.output.force_threshold);
    }
    progress_->update(k_, eng_.time(), phase);
    if (per_rev_ > 0 && (k_ % per_rev_ == 0 || k_ == total_steps_)) {
        revolution_line(watched());
    } else if (k_ % health_every == 0) {
        (void)watched();
    }
    if (eng_.interrupted()) {
        checkpoint();
        throw Interrupted(fmt::format("stopped by signal {} at step {} (t = {:.6g} s); "
                                      "checkpoint {}; continue with --resume {}",
                                      static_cast<int>(g_signal), k_, eng_.time(), ckpt_.string(),
                                      ckpt_.string()));
    }
    if (opt_.stop_after > 0 && k_ - k0_ == opt_.stop_after && k_ < total_steps_) {
        checkpoint();
        if (comm_.rank() == 0)
            std::fprintf(stderr,
                         "[millwear] stopped after %lld steps at step %lld; "
                         "checkpoint %s (continue with --resume)\n",
                         static_cast<long long>(opt_.stop_after), static_cast<long long>(k_),
                         ckpt_.string().c_str());
        return false; // the result file is not written: the run is not finished
    }
    const std::int64_t every = c_.output.checkpoint_every;
    // run() checkpoints at wear-step boundaries itself
    const bool wear_boundary = wear_on_ && per_window_ > 0 && k_ % per_window_ == 0;
    if (every > 0 && k_ % every == 0 && k_ < total_steps_ && !wear_boundary) checkpoint();
    return true;
}

EnergyState CaseRun::watched() {
    try {
        return watch_->check(eng_);
    } catch (const Interrupted&) {
        throw;
    } catch (const RunFailure& e) {
        fail_run(e.what());
    }
}

// A run that blew up or lost balls (docs/robustness.md): its state cannot be resumed, so the
// last good checkpoint is left as it is and named, the failing state goes to a diagnostic
// dump, and the message says where balls escaped and what time step to try. Collective (the
// engine and the watch throw on every rank together).
void CaseRun::fail_run(const std::string& why) {
    const FailureScan f = scan_failure(eng_);
    std::string msg = why;
    const std::size_t n_esc = f.escaped.size() / 5;
    if (n_esc > 0) {
        msg += fmt::format("; {} ball(s) outside the mill:", n_esc);
        const Real turned = eng_.walls().omega() * eng_.time() * 180 / pi;
        for (std::size_t q = 0; q < std::min<std::size_t>(n_esc, 5); ++q) {
            const Real* r = &f.escaped[5 * q];
            const Real lab = liner::mill_angle(r[1], r[2]) * 180 / pi;
            Real mill_frame = std::fmod(lab - turned, 360.0);
            if (mill_frame < 0) mill_frame += 360;
            msg += fmt::format("{} ball {} at {:.1f} deg ({:.1f} deg in the mill frame), "
                               "{:.4g} m from the axis, z = {:.4g} m",
                               q == 0 ? "" : ";", static_cast<long long>(r[0]), lab, mill_frame,
                               r[4], r[3]);
        }
        if (n_esc > 5) msg += fmt::format("; and {} more", n_esc - 5);
    }
    if (f.non_finite > 0)
        msg +=
            fmt::format("; {} ball(s) with a NaN or infinite position or velocity", f.non_finite);
    if (good_ckpt_)
        msg += fmt::format("; last good checkpoint: {} (step {}, t = {:.6g} s)",
                           good_ckpt_->string(), good_step_, good_time_);
    else
        msg += fmt::format("; no checkpoint was written before (output.checkpoint_every = {})",
                           c_.output.checkpoint_every);
    try {
        write_failure_dump(dump_, eng_, f, why);
        msg += fmt::format("; the failing state is in {} (for inspection, not for --resume)",
                           dump_.string());
    } catch (const RunFailure& e) {
        msg += fmt::format("; the diagnostic dump could not be written ({})", e.what());
    }
    if (scene_.dt_scale > 0) {
        const Real f_now = eng_.dt() / scene_.dt_scale;
        msg += fmt::format("; {}rerun with a smaller time step, e.g. scene.dt_fraction = "
                           "{:.3g} (now {:.3g})",
                           n_esc > 0 ? "if no gap in the walls explains it, " : "", 0.5 * f_now,
                           f_now);
    }
    throw RunFailure(msg);
}

// Per revolution of a mill, a line for long runs (bench/scripts/soak.sh reads it): balls, the
// energy balance error since the start and over the revolution, RSS, wall time.
void CaseRun::revolution_line(const EnergyState& e) {
    const double rss = comm_.max(resident_bytes());
    if (comm_.rank() == 0 && opt_.progress)
        std::fprintf(stderr,
                     "[millwear] revolution %lld: %lld balls, energy balance %.4e (this "
                     "revolution %.4e), RSS %.1f MiB, %.1f s\n",
                     static_cast<long long>(
                         std::llround(static_cast<double>(k_) / static_cast<double>(per_rev_))),
                     static_cast<long long>(n_total_), energy_balance_error(e0_, e),
                     energy_balance_error(rev_start_ ? *rev_start_ : e0_, e),
                     rss / (1024.0 * 1024.0), seconds_since(run_start_));
    rev_start_ = e;
}

// ---- wear update ------------------------------------------------------------------------------

// One wear step's update (docs/physics.md §8): the window's energies -> V -> S^2 -> new heights,
// then the step is booked. An update that cannot be taken stops the run (fail_update).
void CaseRun::wear_update(std::int64_t w) {
    liner::MillLiner* lp = eng_.mill_liner();
    if (lp == nullptr) throw RunFailure("wear cycle without a mill liner");
    const WindowSummary ws = summarise_window(eng_, c_.output.force_threshold);
    if (lp->n_kinds() > 1) {
        wear_update_kinds(w, ws);
        return;
    }
    WearStepRecord r;
    r.height = lp->grid().h;
    r.s = lp->grid().s;
    r.impact = ws.cell_impact;
    r.abrasion = ws.cell_abrasion;
    r.power = ws.power;
    r.torque = ws.torque;
    r.toe = ws.toe_mean;
    r.shoulder = ws.shoulder_mean;
    // the window's row of the table, its charge angle from the sums at the window's start (kept
    // in checkpoints: also a window resumed in its middle)
    r.age = blocks_.row(ws, reduce_spectra(eng_.ledger(), eng_.config().book, comm_));
    r.charge_angle = r.age.value[3];
    std::vector<Real> e_imp, e_abr;
    predict_volumes(w, ws, r, e_imp, e_abr);
    StepTime t{r.hours, r.rate};
    const WearOutcome o = solve_timed(*c_.wear, r.height, t, [&](Real rate) {
        r.rate = rate;
        r.predicted =
            wear::wear_volumes(e_imp, e_abr, {c_.wear->a_impact, c_.wear->a_abrasion}, rate);
        ++r.solves;
        return update_profile(w, r);
    });
    r.hours = t.hours;
    try {
        lp->set_heights(o.heights); // CGAL-checked; RunFailure if the worn mesh is invalid
    } catch (const RunFailure& e) {
        fail_update(w, r, &o, e.what());
    }
    book_wear_step(w, std::move(r), o);
    if (w + 1 < n_windows_ && !life_stop_)
        reset_window(eng_.ledger()); // the last window goes to /cells
}

// V of every cell (docs/physics.md §6) from the window's energies, and W into the step's record.
void CaseRun::predict_volumes(std::int64_t w, const WindowSummary& ws, WearStepRecord& r,
                              std::vector<Real>& e_imp, std::vector<Real>& e_abr, int kind) {
    const liner::LifterGrid& g = eng_.mill_liner()->grid(kind);
    r.flank_impact = ws.flank_impact_by_cell;
    r.flank_abrasion = ws.flank_abrasion_by_cell;
    // the flanks wear the end cells (docs/wear.md §1)
    const bool cells = ws.cell_impact.size() == static_cast<std::size_t>(g.n()) * g.m();
    e_imp = cells ? wear::with_flank_energies(ws.cell_impact, ws.flank_impact_by_cell, g.n(), g.m())
                  : ws.cell_impact;
    e_abr =
        cells ? wear::with_flank_energies(ws.cell_abrasion, ws.flank_abrasion_by_cell, g.n(), g.m())
              : ws.cell_abrasion;
    Real weighted = 0;
    for (std::size_t q = 0; q < e_imp.size(); ++q)
        weighted += c_.wear->a_impact * e_imp[q] + c_.wear->a_abrasion * e_abr[q];
    if (!(weighted > 0)) {
        r.predicted.assign(r.impact.size(), 0.0);
        fail_update(w, r, nullptr,
                    "the recorded window booked no energy on the lifter cells, so there is "
                    "nothing to wear; record longer (run.record_revolutions) or check the charge "
                    "reaches the lifters");
    }
    r.rate = wear_rate(c_, g, ws, e_imp, e_abr, wear_);
    if (has_real_time(*c_.wear)) {
        try {
            r.hours = plan_step(*c_.wear, g, e_imp, e_abr, ws.window).hours;
        } catch (const RunFailure& e) {
            fail_update(w, r, nullptr, e.what());
        }
    }
    r.solves = 0;
    r.predicted =
        wear::wear_volumes(e_imp, e_abr, {c_.wear->a_impact, c_.wear->a_abrasion}, r.rate);
}

// The new heights that minimise S^2 for the step's V (docs/physics.md §7), when they can be taken:
// finite, one per node, and converged unless wear.require_convergence = false.
WearOutcome CaseRun::update_profile(std::int64_t w, const WearStepRecord& r, int kind) {
    const liner::LifterGrid& g = eng_.mill_liner()->grid(kind);
    WearProblem prob;
    prob.comm = comm_.get();
    prob.grid = &g;
    prob.volume = r.predicted;
    prob.length = g.length();
    prob.y_min = c_.wear->y_min;
    prob.objective = &c_.wear->objective;
    prob.fixed_nodes = c_.wear->fixed_nodes;
    WearOutcome o;
    try {
        o = opt_.solver(prob);
    } catch (const RunFailure& e) {
        fail_update(w, r, nullptr, e.what());
    }
    const auto bad =
        std::count_if(o.heights.begin(), o.heights.end(), [](Real h) { return !std::isfinite(h); });
    if (o.heights.size() != g.h.size() || bad > 0)
        fail_update(w, r, &o,
                    fmt::format("the profile update returned {} heights for {} nodes, {} of them "
                                "not finite ({})",
                                o.heights.size(), g.h.size(), bad, o.converged_reason));
    if (!o.converged && c_.wear->require_convergence)
        fail_update(
            w, r, &o,
            fmt::format("the profile update did not converge ({} after {} iterations), with {} "
                        "multiplier rounds and coplanarity residual {:.3g} m; change "
                        "the solver's settings ([wear.objective], e.g. "
                        "wear.objective.tao.tao_max_it) or take such an update anyway "
                        "with wear.require_convergence = false",
                        o.converged_reason, o.iterations, o.multiplier_rounds,
                        o.max_coplanarity_residual));
    return o;
}

// A taken update: the step's record (what /wear/step_NNN and the checkpoints hold), the new
// heights of the wear state, the progress line and the replacement criterion.
void CaseRun::book_wear_step(std::int64_t w, WearStepRecord r, const WearOutcome& o) {
    const std::vector<int> reached = r.take(o, c_.wear->y_min);
    book_profile_state(eng_.mill_liner()->grid(), *c_.wear, wear_.steps, start_hours(0), r, o);
    if (comm_.rank() == 0 && !o.converged)
        std::fprintf(stderr,
                     "[millwear] warning: wear step %lld: the profile update did not converge "
                     "(%s after %d iterations), with %d multiplier rounds and coplanarity residual "
                     "%.3g m; taken (wear.require_convergence = false)\n",
                     static_cast<long long>(w + 1), o.converged_reason.c_str(), o.iterations,
                     o.multiplier_rounds, o.max_coplanarity_residual);
    if (comm_.rank() == 0 && opt_.progress)
        std::fprintf(stderr,
                     "[millwear] wear step %lld/%lld: W = %.4g m^3/J, sum V = %.4g "
                     "m^3, sum V' = %.4g m^3, %d iterations, power %.4g W%s\n",
                     static_cast<long long>(w + 1), static_cast<long long>(n_windows_), r.rate,
                     o.sum_V, o.sum_V_removed, o.iterations, r.power,
                     std::isnan(r.service_hours)
                         ? ""
                         : fmt::format("; {:.6g} h (service {} h), {:.4g} % of the volume lost, "
                                       "max height {:.4g} mm, deepest node {:.3g} mm",
                                       r.hours, thousands(r.service_hours),
                                       100 * r.volume_lost_fraction, 1000 * r.max_height_after,
                                       1000 * r.max_depth)
                               .c_str());
    if (comm_.rank() == 0 && !reached.empty()) {
        std::string when = std::isnan(r.service_hours)
                               ? std::string()
                               : fmt::format(", {} h of service", thousands(r.service_hours));
        std::fprintf(stderr,
                     "[millwear] replacement criterion: %zu node(s) reached "
                     "wear.y_min = %.4g m at wear step %lld%s\n",
                     reached.size(), c_.wear->y_min, static_cast<long long>(w + 1), when.c_str());
    }
    wear_.steps.push_back(std::move(r));
    wear_.heights = o.heights;
    if (comm_.rank() == 0) write_wear_table(csv_, wear_.steps);
    if (c_.wear->life.any() && find_life(c_.wear->life, wear_.steps, 0).met()) life_stop_ = true;
}

namespace {
/// The window of the lifters of kind `kind` alone: its cells' and flanks' energies the mean over
/// those lifters (from the per-lifter cell energies and the facets' energies), the rest the
/// whole mill's (power, toe, shoulder).
WindowSummary kind_window(const WindowSummary& ws, const liner::MillLiner& liner, int kind) {
    WindowSummary k = ws;
    const std::vector<int> mine = liner.lifters_of_kind(kind);
    const auto nm = ws.cell_impact.size();
    const auto nk = static_cast<Real>(std::max<std::size_t>(1, mine.size()));
    if (ws.cell_impact_by_lifter.size() < static_cast<std::size_t>(liner.n_lifters()) * nm)
        return k;
    k.cell_impact.assign(nm, 0.0);
    k.cell_abrasion.assign(nm, 0.0);
    for (const int l : mine)
        for (std::size_t q = 0; q < nm; ++q) {
            k.cell_impact[q] += ws.cell_impact_by_lifter[static_cast<std::size_t>(l) * nm + q] / nk;
            k.cell_abrasion[q] +=
                ws.cell_abrasion_by_lifter[static_cast<std::size_t>(l) * nm + q] / nk;
        }
    k.flank_impact_by_cell.assign(ws.flank_impact_by_cell.size(), 0.0);
    k.flank_abrasion_by_cell.assign(ws.flank_abrasion_by_cell.size(), 0.0);
    const int nf = static_cast<int>(ws.facet_impact.size());
    for (int f = 0; f < nf; ++f) {
        const auto info = liner.facet(f);
        if (info.lifter < 0 || liner.kind_of(info.lifter) != kind) continue;
        if (info.i >= 0 && info.i < ws.n) continue;
        const std::size_t q =
            static_cast<std::size_t>(info.i < 0 ? 0 : ws.m) + static_cast<std::size_t>(info.j);
        if (q >= k.flank_impact_by_cell.size()) continue;
        k.flank_impact_by_cell[q] += ws.facet_impact[static_cast<std::size_t>(f)] / nk;
        k.flank_abrasion_by_cell[q] += ws.facet_abrasion[static_cast<std::size_t>(f)] / nk;
    }
    return k;
}
} // namespace

// Mixed lifters: each kind's V from the mean energies of its own lifters, one profile update per
// kind. Every kind advances the same hours: with adaptive steps the smallest any kind needs (the
// kind that needs it is solved with solve_timed's correction first, the others once with its
// hours); with fixed steps or no real time the rate per window joule is the same for all kinds.
void CaseRun::wear_update_kinds(std::int64_t w, const WindowSummary& ws) {
    liner::MillLiner* lp = eng_.mill_liner();
    const int nk = lp->n_kinds();
    const AgeRow age = blocks_.row(ws, reduce_spectra(eng_.ledger(), eng_.config().book, comm_));
    std::vector<WearStepRecord> rs(static_cast<std::size_t>(nk));
    std::vector<std::vector<Real>> e_imp(rs.size()), e_abr(rs.size());
    int lead = 0; // the kind that sets the step's hours
    for (int q = 0; q < nk; ++q) {
        const WindowSummary wk = kind_window(ws, *lp, q);
        WearStepRecord& r = rs[static_cast<std::size_t>(q)];
        r.height = lp->grid(q).h;
        r.s = lp->grid(q).s;
        r.impact = wk.cell_impact;
        r.abrasion = wk.cell_abrasion;
        r.power = ws.power;
        r.torque = ws.torque;
        r.toe = ws.toe_mean;
        r.shoulder = ws.shoulder_mean;
        r.age = age;
        r.charge_angle = r.age.value[3];
        predict_volumes(w, wk, r, e_imp[static_cast<std::size_t>(q)],
                        e_abr[static_cast<std::size_t>(q)], q);
        if (r.hours < rs[static_cast<std::size_t>(lead)].hours) lead = q;
    }
    std::vector<WearOutcome> os(rs.size());
    auto solve_kind = [&](int q, Real rate) {
        WearStepRecord& r = rs[static_cast<std::size_t>(q)];
        r.rate = rate;
        r.predicted = wear::wear_volumes(e_imp[static_cast<std::size_t>(q)],
                                         e_abr[static_cast<std::size_t>(q)],
                                         {c_.wear->a_impact, c_.wear->a_abrasion}, rate);
        ++r.solves;
        return update_profile(w, r, q);
    };
    WearStepRecord& rl = rs[static_cast<std::size_t>(lead)];
    StepTime t{rl.hours, rl.rate};
    os[static_cast<std::size_t>(lead)] =
        solve_timed(*c_.wear, rl.height, t, [&](Real rate) { return solve_kind(lead, rate); });
    for (int q = 0; q < nk; ++q) {
        WearStepRecord& r = rs[static_cast<std::size_t>(q)];
        r.hours = t.hours;
        if (q != lead) os[static_cast<std::size_t>(q)] = solve_kind(q, t.rate);
    }
    for (int q = 0; q < nk; ++q) {
        try {
            lp->set_heights(q, os[static_cast<std::size_t>(q)].heights);
        } catch (const RunFailure& e) {
            // the kinds already set go back to the step's start: a failed step wears none
            for (int k = 0; k < q; ++k) lp->set_heights(k, rs[static_cast<std::size_t>(k)].height);
            fail_update(w, rs[static_cast<std::size_t>(q)], &os[static_cast<std::size_t>(q)],
                        fmt::format("lifter kind {}: {}", q, e.what()), q, &rs[0]);
        }
    }
    if (wear_.kind_steps.empty()) {
        wear_.kind_steps.resize(static_cast<std::size_t>(nk - 1));
        wear_.kind_heights.resize(static_cast<std::size_t>(nk - 1));
    }
    for (int q = 1; q < nk; ++q)
        book_kind_step(w, q, std::move(rs[static_cast<std::size_t>(q)]),
                       os[static_cast<std::size_t>(q)]);
    book_wear_step(w, std::move(rs[0]), os[0]);
    if (w + 1 < n_windows_ && !life_stop_) reset_window(eng_.ledger());
}

void CaseRun::book_kind_step(std::int64_t w, int kind, WearStepRecord r, const WearOutcome& o) {
    const std::vector<int> reached = r.take(o, c_.wear->y_min);
    auto& done = wear_.kind_steps[static_cast<std::size_t>(kind - 1)];
    book_profile_state(eng_.mill_liner()->grid(kind), *c_.wear, done, start_hours(kind), r, o);
    if (comm_.rank() == 0 && opt_.progress)
        std::fprintf(stderr,
                     "[millwear] wear step %lld/%lld, lifter kind %d: sum V = %.4g m^3, sum V' = "
                     "%.4g m^3, %d iterations; %.4g %% of the volume lost, max height %.4g mm%s\n",
                     static_cast<long long>(w + 1), static_cast<long long>(n_windows_), kind,
                     o.sum_V, o.sum_V_removed, o.iterations, 100 * r.volume_lost_fraction,
                     1000 * r.max_height_after,
                     reached.empty() ? "" : "; a node reached wear.y_min");
    done.push_back(std::move(r));
    wear_.kind_heights[static_cast<std::size_t>(kind - 1)] = o.heights;
    if (c_.wear->life.any() && find_life(c_.wear->life, done, 0).met()) life_stop_ = true;
}

// A wear update that cannot be taken (the worn mesh invalid, the solver not converged, no
// energy to wear): its DEM window is healthy, so nothing computed is lost. The result so far is
// written (every completed step, and the failed step's window in /wear/step_NNN with the
// reason), the attempted update goes to OUT.failed.h5, and the last checkpoint (at the latest
// the one at the start of the step) is named for --resume with changed [wear] settings.
// Collective: every rank has the same outcome and the same mesh.
void CaseRun::fail_update(std::int64_t w, const WearStepRecord& r, const WearOutcome* o,
                          const std::string& why, int kind, const WearStepRecord* window0) {
    FailedUpdate fu{w,
                    why,
                    r,
                    kind,
                    window0 != nullptr ? *window0 : r,
                    o ? std::optional<WearOutcome>(*o) : std::nullopt};
    std::string msg =
        fmt::format("wear step {} of {} failed at its profile update: {}", w + 1, n_windows_, why);
    write_results(&fu);
    msg += w == 0 ? fmt::format("; the result so far is in {} (no completed wear step; the "
                                "energies of wear step 1)",
                                out_.string())
                  : fmt::format("; the result so far is in {} (wear steps 1 to {} and the "
                                "energies of wear step {})",
                                out_.string(), w, w + 1);
    try {
        write_failed_update(comm_.get(), dump_, fu, eng_.mill_liner()->grid(kind),
                            eng_.step_count(), eng_.time());
        msg += fmt::format("; the attempted update is in {}", dump_.string());
    } catch (const RunFailure& e) {
        msg += fmt::format("; the attempted update could not be written ({})", e.what());
    }
    if (good_ckpt_)
        msg += fmt::format("; change [wear] (e.g. with --set) and continue with --resume {} "
                           "(step {}, t = {:.6g} s{})",
                           good_ckpt_->string(), good_step_, good_time_,
                           good_step_ == window_start(w)
                               ? fmt::format(", the start of wear step {}", w + 1)
                               : std::string());
    throw RunFailure(msg);
}

// ---- checkpoint -------------------------------------------------------------------------------

void CaseRun::checkpoint() {
    (void)watched(); // never checkpoint a state that has blown up
    // the frames file of the checkpoint this one replaces, removed once it is replaced
    const int had = comm_.broadcast(comm_.rank() == 0 && std::filesystem::exists(ckpt_) ? 1 : 0);
    std::filesystem::path old_frames;
    if (had) {
        try {
            old_frames = checkpoint_trajectory(comm_.get(), ckpt_).file;
        } catch (const InputError&) { // not a checkpoint: it is replaced anyway
        }
    }
    meta_.loop_step = k_;
    meta_.wear_step = static_cast<std::int64_t>(wear_.steps.size());
    wear_.blocks = blocks_.pack();
    meta_.extra = wear_.pack();
    meta_.trajectory_frames = rec_.trajectory_frames();
    meta_.trajectory_file.clear();
    std::filesystem::path frames;
    if (meta_.trajectory_frames > 0) { // the frames so far, beside the checkpoint
        frames = trajectory_frames_path(ckpt_, fmt::format("{}-{:x}", k_, run_tag_));
        file_.flush();
        output::H5File::copy_atomic(comm_.get(), file_.open_path(), frames);
        meta_.trajectory_file = frames.filename().string();
    }
    file_.release(); // one HDF5 file open at a time (the frames reopen it)
    write_checkpoint(ckpt_, eng_, rec_, meta_);
    if (comm_.rank() == 0 && !old_frames.empty() && old_frames != frames) {
        std::error_code ec;
        std::filesystem::remove(old_frames, ec);
    }
    good_ckpt_ = ckpt_;
    good_step_ = k_;
    good_time_ = eng_.time();
}

// ---- write ------------------------------------------------------------------------------------

void CaseRun::write_results(const FailedUpdate* failed) {
    const EnergyState e1 = watched(); // a run that blew up in its last steps writes no result
    RunTotals totals;
    totals.e0 = e0_;
    totals.e1 = e1;
    totals.steps = failed || life_stop_ ? k_ : total_steps_;
    totals.timed_steps = totals.steps - k0_;
    totals.step_seconds = comm_.max(step_seconds_);
    totals.setup_seconds = setup_seconds_;
    totals.n_particles = n_total_;
    rec_.finish(eng_, totals);
    output::XdmfContent wear_series; // the worn lifter of every step, for OUT.wear.xdmf
    if (const liner::MillLiner* lp = eng_.mill_liner(); wear_on_ && lp) {
        write_wear(file_, wear_, lp->grid(), *c_.wear, c_.output, eng_.config().book,
                   start_hours(0), failed);
        write_wear_kinds(file_, wear_, *lp, *c_.wear, kind_start_);
        wear_series.wear_frames = write_wear_meshes(
            file_, *lp, wear_.steps, failed ? &failed->window : nullptr, start_hours(0));
    }
    if (wear_on_ && comm_.rank() == 0) write_wear_table(csv_, wear_.steps, failed);
    if (scene_.mill && !wear_on_ && blocks_.started()) // the one window's row, as a wear step's
        write_window_row(file_, blocks_.row(summarise_window(eng_, c_.output.force_threshold), {}),
                         c_.output);
    file_.commit();
    rec_.write_companions(out_);
    if (c_.output.xdmf && comm_.rank() == 0 && !wear_series.wear_frames.empty())
        output::write_xdmf_wear(output::wear_xdmf_path(out_), out_, wear_series);
    if (!failed) { // the summary on stdout; with -q the warnings alone on stderr (collective)
        const std::string summary = result_summary(comm_.get(), out_, !opt_.progress);
        if (comm_.rank() == 0) std::fputs(summary.c_str(), opt_.progress ? stdout : stderr);
    }
    if (const liner::MillLiner* lp = eng_.mill_liner();
        wear_on_ && lp && comm_.rank() == 0 && !failed)
        std::fprintf(
            stderr, "[millwear] %s\n",
            (wear_.kind_steps.empty()
                 ? life_line(*c_.wear, find_life(c_.wear->life, wear_.steps, 0), wear_.steps)
                 : [&] {
                       const auto [kind, life] = first_kind_life(*c_.wear, wear_, kind_start_);
                       return fmt::format("lifter kind {} of {}: {}", kind,
                                          wear_.kind_steps.size() + 1,
                                          life_line(*c_.wear, life, wear_.of_kind(kind)));
                   }())
                .c_str());
    if (comm_.rank() == 0 && opt_.progress && !failed)
        std::fprintf(stderr, "[millwear] wrote %s (%.3g particle-steps/s over %lld steps)\n",
                     out_.string().c_str(),
                     static_cast<double>(n_total_) * static_cast<double>(totals.timed_steps) /
                         std::max(totals.step_seconds, 1e-12),
                     static_cast<long long>(totals.timed_steps));
}

} // namespace

std::filesystem::path wear_table_path(const std::filesystem::path& result) {
    std::filesystem::path p = result;
    p.replace_extension();
    return p.string() + ".wear.csv";
}

void run_case(MPI_Comm comm, const io::CaseSpec& c, const RunOptions& opt) {
    // the semi-empirical wear life: no DEM scene at all (docs/models.md §1)
    if (c.wear && c.wear->energies == io::WearEnergies::surrogate)
        return run_surrogate_case(comm, c, opt);
    CaseRun(comm, c, opt).run();
}

} // namespace mw::sim
