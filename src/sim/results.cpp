#include "millwear/sim/results.hpp"

#include "millwear/core/error.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/io/case_dump.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/output/xdmf.hpp"
#include "millwear/parallel/comm.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <tuple>

namespace mw::sim {

namespace {

constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();

} // namespace

Real energy_balance_residual(const EnergyState& e0, const EnergyState& e1) {
    return e1.total() - e0.total();
}

Real energy_balance_error(const EnergyState& e0, const EnergyState& e1) {
    const Real dissipated = (e1.impact + e1.abrasion) - (e0.impact + e0.abrasion);
    const Real scale = std::max({std::abs(e1.drive_work - e0.drive_work), std::abs(dissipated),
                                 std::abs(e0.kinetic + e0.stored), 1e-300});
    return energy_balance_residual(e0, e1) / scale;
}

std::pair<Real, Real> toe_and_shoulder(std::span<const Real> f, Real threshold) {
    // A per-degree curve over a few revolutions is noisy: a gap of up to `gap` degrees below the
    // threshold inside the loaded arc does not end it, and the toe must start a run of at least
    // `run` degrees above it. A NaN bin was never visited: it is neither above nor below, and a
    // crossing is only taken where the bins on both sides of it were seen.
    constexpr int gap = 5, run = 3;
    if (f.size() != 360) return {nan, nan};
    auto at = [&](int deg) { return f[static_cast<std::size_t>(((deg % 360) + 360) % 360)]; };
    auto known = [&](int deg) { return std::isfinite(at(deg)); };
    auto above = [&](int deg) { return known(deg) && at(deg) > threshold; };
    auto run_above = [&](int deg) {
        for (int q = 0; q < run; ++q)
            if (!above(deg + q)) return false;
        return true;
    };
    int toe = -1;
    for (int d = 90; d < 90 + 360 && toe < 0; ++d) {
        // the rise is taken where the bin before it was seen below the threshold
        if (known(d - 1) && at(d - 1) <= threshold && run_above(d)) toe = d;
    }
    if (toe < 0) return {nan, nan};
    int last = toe;
    bool ended = false;
    for (int d = toe + 1, below = 0; d < toe + 360; ++d) {
        if (!known(d)) return {nan, nan}; // the loaded arc runs into degrees never visited
        if (at(d) > threshold) {
            last = d;
            below = 0;
        } else if (++below > gap) {
            ended = true;
            break;
        }
    }
    if (!ended) return {nan, nan}; // loaded all the way round: no shoulder
    // the crossings, linear between the bin centres on either side of them
    const Real f0 = at(toe - 1), f1 = at(toe);
    const Real t = (toe - 0.5) + (threshold - f0) / (f1 - f0);
    const Real g0 = at(last), g1 = at(last + 1);
    const Real sh = (last + 0.5) + (g0 - threshold) / (g0 - g1);
    auto wrap = [](Real a) {
        const Real w = std::fmod(a, 360.0);
        return w < 0 ? w + 360.0 : w;
    };
    return {wrap(t), wrap(sh)};
}

CircularStats circular_stats_deg(std::span<const Real> deg) {
    CircularStats st;
    Real sx = 0, sy = 0;
    for (Real a : deg)
        if (std::isfinite(a)) {
            sx += std::cos(a * pi / 180);
            sy += std::sin(a * pi / 180);
            ++st.count;
        }
    if (st.count == 0) return st;
    Real m = std::atan2(sy, sx) * 180 / pi;
    if (m < 0) m += 360;
    if (m >= 360) m -= 360;
    st.mean = m;
    Real lo = 0, hi = 0;
    for (Real a : deg)
        if (std::isfinite(a)) {
            Real d = std::fmod(a - m, 360.0);
            if (d > 180) d -= 360;
            if (d <= -180) d += 360;
            lo = std::min(lo, d);
            hi = std::max(hi, d);
        }
    auto wrap = [](Real a) {
        const Real w = std::fmod(a, 360.0);
        return w < 0 ? w + 360.0 : w;
    };
    st.earliest = wrap(m + lo);
    st.latest = wrap(m + hi);
    return st;
}

LifterAngles lifter_angles(std::span<const Real> fn, std::span<const Real> ft,
                           std::span<const std::int64_t> samples, int nl, Real threshold,
                           Real revolutions) {
    LifterAngles a;
    const auto unl = static_cast<std::size_t>(std::max(nl, 0));
    a.toe.assign(unl, nan);
    a.shoulder.assign(unl, nan);
    if (nl <= 0 || fn.size() != unl * 360 || ft.size() != fn.size() || samples.size() != fn.size())
        return a;
    std::vector<Real> mag(360);
    for (std::size_t k = 0; k < unl; ++k) {
        for (std::size_t d = 0; d < 360; ++d) mag[d] = std::hypot(fn[k * 360 + d], ft[k * 360 + d]);
        std::tie(a.toe[k], a.shoulder[k]) = toe_and_shoulder(mag, threshold);
    }
    // every lifter's visits pooled per degree: the force sums over the summed samples
    a.pooled_normal.assign(360, nan);
    a.pooled_tangential.assign(360, nan);
    a.full_revolution = true;
    for (std::size_t d = 0; d < 360; ++d) {
        Real n = 0, sn = 0, st = 0;
        for (std::size_t k = 0; k < unl; ++k) {
            const std::size_t q = k * 360 + d;
            if (samples[q] <= 0) {
                a.full_revolution = false;
                continue;
            }
            const auto c = static_cast<Real>(samples[q]);
            n += c;
            sn += fn[q] * c;
            st += ft[q] * c;
        }
        if (n > 0) {
            a.pooled_normal[d] = sn / n;
            a.pooled_tangential[d] = st / n;
        }
        mag[d] = std::hypot(a.pooled_normal[d], a.pooled_tangential[d]);
    }
    std::tie(a.toe_pooled, a.shoulder_pooled) = toe_and_shoulder(mag, threshold);
    a.toe_lifters = circular_stats_deg(a.toe);
    a.shoulder_lifters = circular_stats_deg(a.shoulder);
    if (a.full_revolution) {
        a.toe_mean = a.toe_lifters.mean;
        a.shoulder_mean = a.shoulder_lifters.mean;
        a.source = "lifters";
        if (a.toe_lifters.count < nl)
            a.warnings.push_back(fmt::format(
                "toe and shoulder from {} of {} lifters: the force on the others did not rise "
                "above output.force_threshold = {:.4g} N and fall back below it in the record",
                a.toe_lifters.count, nl, threshold));
    } else {
        a.toe_mean = a.toe_pooled;
        a.shoulder_mean = a.shoulder_pooled;
        a.source = "pooled";
        a.warnings.push_back(fmt::format(
            "the record ({:.3g} revolution) is shorter than one revolution per lifter: toe and "
            "shoulder are those of the force curve of all {} lifters pooled ({} of them passed "
            "both on their own); record at least 1 revolution (run.record_revolutions) for "
            "per-lifter values",
            revolutions, nl, a.toe_lifters.count));
    }
    return a;
}

RunRecorder::RunRecorder(const io::CaseSpec& c, const Scene& s, Engine& eng, output::H5File& file)
    : case_(c)
    , scene_(s)
    , file_(file) {
    n_total_ = eng.global_count();
    rank_ = eng.decomposition().rank();
    if (c.output.trajectory_every > 0) {
        traj_x_.emplace(file_.series("/particles/trajectory/position", 3, n_total_, "m"));
        traj_v_.emplace(file_.series("/particles/trajectory/velocity", 3, n_total_, "m/s"));
        traj_w_.emplace(
            file_.series("/particles/trajectory/angular_velocity", 3, n_total_, "rad/s"));
    }
    if (s.mill && c.output.pdp) {
        pdp_nx_ = static_cast<int>(c.output.pdp_nx);
        pdp_ny_ = static_cast<int>(c.output.pdp_ny);
        pdp_half_ = 0.5 * c.mill->diameter;
        pdp_counts_.assign(static_cast<std::size_t>(pdp_nx_ * pdp_ny_), 0.0);
    }
    if (s.mill) {
        // the sector of Figs. 8.2/8.6 (output.kinematics; by default a 10-degree wedge about
        // 6 o'clock, through the charge)
        kin_lo_ = c.output.kinematics_from_deg * pi / 180;
        kin_hi_ = c.output.kinematics_to_deg * pi / 180;
        kin_R_ = 0.5 * c.mill->diameter;
        kin_count_.assign(kin_bins_, 0.0);
        kin_vsum_.assign(kin_bins_, 0.0);
    }
    trace_ids_ = c.output.trace_ids;
    std::sort(trace_ids_.begin(), trace_ids_.end());
    set_provenance({});
}

void RunRecorder::sample(Engine& eng, bool initial) {
    const std::int64_t step = eng.step_count();
    const ParticleStore& p = eng.particles();
    if (case_.output.timeseries_every > 0 && step % case_.output.timeseries_every == 0) {
        Real v[2] = {eng.ledger().torque_now, integrate::kinetic_energy(p)};
        eng.decomposition().comm().sum_in_place(std::span<Real>(v));
        ts_time_.push_back(eng.time());
        ts_torque_.push_back(initial ? 0.0 : v[0]);
        ts_power_.push_back(initial ? 0.0 : v[0] * eng.walls().omega());
        ts_kinetic_.push_back(v[1]);
    }
    if (traj_x_ && step % case_.output.trajectory_every == 0) {
        const std::span<const StoreId> ids(p.id.data(), p.n_owned);
        traj_x_->append(ids, p.position.raw().first(3 * p.n_owned), eng.time());
        traj_v_->append(ids, p.velocity.raw().first(3 * p.n_owned), eng.time());
        traj_w_->append(ids, p.omega.raw().first(3 * p.n_owned), eng.time());
    }
    if (!trace_ids_.empty() && step % case_.output.trace_every == 0) {
        for (std::size_t i = 0; i < p.n_owned; ++i)
            if (std::binary_search(trace_ids_.begin(), trace_ids_.end(), p.id[i])) {
                const Vec3 x = p.position[i];
                trace_rows_.insert(trace_rows_.end(),
                                   {static_cast<Real>(p.id[i]), eng.time(), x.x(), x.y(), x.z()});
            }
    }
    if (!eng.recording() || initial) return;
    if (!pdp_counts_.empty() && step % case_.output.pdp_every == 0) {
        const Real w = 2 * pdp_half_;
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            const Vec3 x = p.position[i];
            const auto ix = static_cast<int>((x.x() + pdp_half_) / w * pdp_nx_);
            const auto iy = static_cast<int>((x.y() + pdp_half_) / w * pdp_ny_);
            if (ix >= 0 && ix < pdp_nx_ && iy >= 0 && iy < pdp_ny_)
                pdp_counts_[static_cast<std::size_t>(ix * pdp_ny_ + iy)] += 1.0;
            const Real m = mass_of(p, i);
            com_x_ += m * x.x();
            com_y_ += m * x.y();
            com_w_ += m;
            // tangential velocity (along the rotation) against radius in the sector
            const Real th = liner::mill_angle(x.x(), x.y());
            if (th >= kin_lo_ && th < kin_hi_) {
                const Real r = std::hypot(x.x(), x.y());
                const Vec3 e_t(-x.y() / r, x.x() / r, 0); // z x e_r: direction of rotation
                const Real vt = e_t.dot(p.velocity[i]);
                const auto b =
                    static_cast<std::size_t>(std::min<Real>(kin_bins_ - 1, r / kin_R_ * kin_bins_));
                kin_count_[b] += 1;
                kin_vsum_[b] += vt;
                kin_fit_[0] += 1;
                kin_fit_[1] += r;
                kin_fit_[2] += vt;
                kin_fit_[3] += r * r;
                kin_fit_[4] += r * vt;
            }
        }
    }
}

RunRecorder::State RunRecorder::state() const {
    State st;
    st.series.push_back(static_cast<Real>(ts_time_.size()));
    for (const auto* v : {&ts_time_, &ts_torque_, &ts_power_, &ts_kinetic_})
        st.series.insert(st.series.end(), v->begin(), v->end());
    st.local = pdp_counts_;
    st.local.insert(st.local.end(), {com_x_, com_y_, com_w_});
    st.local.insert(st.local.end(), kin_count_.begin(), kin_count_.end());
    st.local.insert(st.local.end(), kin_vsum_.begin(), kin_vsum_.end());
    st.local.insert(st.local.end(), kin_fit_.begin(), kin_fit_.end());
    st.trace = trace_rows_;
    return st;
}

void RunRecorder::set_state(const State& st, const std::string& source) {
    const auto n = st.series.empty() ? std::size_t{0} : static_cast<std::size_t>(st.series[0]);
    const std::size_t nk = kin_count_.size();
    if (st.series.size() != 1 + 4 * n ||
        st.local.size() != pdp_counts_.size() + 3 + 2 * nk + kin_fit_.size())
        throw InputError(source, "/recorder",
                         "its sampler sizes do not match this case (output.pdp or the kinematics "
                         "sector changed since the checkpoint)");
    std::size_t k = 1;
    for (auto* v : {&ts_time_, &ts_torque_, &ts_power_, &ts_kinetic_}) {
        v->assign(st.series.begin() + static_cast<std::ptrdiff_t>(k),
                  st.series.begin() + static_cast<std::ptrdiff_t>(k + n));
        k += n;
    }
    std::copy(st.local.begin(), st.local.begin() + static_cast<std::ptrdiff_t>(pdp_counts_.size()),
              pdp_counts_.begin());
    com_x_ = st.local[pdp_counts_.size()];
    com_y_ = st.local[pdp_counts_.size() + 1];
    com_w_ = st.local[pdp_counts_.size() + 2];
    auto at = st.local.begin() + static_cast<std::ptrdiff_t>(pdp_counts_.size() + 3);
    std::copy(at, at + static_cast<std::ptrdiff_t>(nk), kin_count_.begin());
    at += static_cast<std::ptrdiff_t>(nk);
    std::copy(at, at + static_cast<std::ptrdiff_t>(nk), kin_vsum_.begin());
    at += static_cast<std::ptrdiff_t>(nk);
    std::copy(at, at + static_cast<std::ptrdiff_t>(kin_fit_.size()), kin_fit_.begin());
    trace_rows_ = st.trace;
}

void RunRecorder::keep_trajectory_frames(std::int64_t frames, const std::string& source) {
    if (!traj_x_) {
        if (frames > 0)
            throw InputError(source, "output.trajectory_every",
                             "the checkpoint has trajectory frames but this case writes none");
        return;
    }
    for (auto* s : {&*traj_x_, &*traj_v_, &*traj_w_}) {
        if (static_cast<std::int64_t>(s->frames()) < frames)
            throw InputError(source, "--resume",
                             fmt::format("holds {} trajectory frames, the checkpoint needs {}",
                                         s->frames(), frames));
        s->truncate(static_cast<hsize_t>(frames));
    }
}

void RunRecorder::write_particles(Engine& eng) {
    const ParticleStore& p = eng.particles();
    const std::size_t n = p.n_owned;
    const std::span<const StoreId> ids(p.id.data(), n);
    file_.write_by_id("/particles/final/position", ids, p.position.raw().first(3 * n), 3, n_total_,
                      "m");
    file_.write_by_id("/particles/final/velocity", ids, p.velocity.raw().first(3 * n), 3, n_total_,
                      "m/s");
    file_.write_by_id("/particles/final/angular_velocity", ids, p.omega.raw().first(3 * n), 3,
                      n_total_, "rad/s");
    file_.write_by_id("/particles/final/radius", ids, std::span<const Real>(p.radius.data(), n), 1,
                      n_total_, "m");
    file_.write_by_id("/particles/final/id", ids, ids, 1, n_total_);
    file_.write_by_id("/particles/final/material", ids,
                      std::span<const TypeId>(p.material.data(), n), 1, n_total_);
    if (eng.config().book.ball_energies) {
        file_.write_by_id("/particles/final/impact_energy", ids,
                          std::span<const Real>(p.e_impact.data(), n), 1, n_total_, "J");
        file_.write_by_id("/particles/final/abrasion_energy", ids,
                          std::span<const Real>(p.e_abrasion.data(), n), 1, n_total_, "J");
    }
}

void RunRecorder::finish(Engine& eng, const RunTotals& t) {
    const parallel::Comm& comm = eng.decomposition().comm();
    const int ranks = comm.size();
    write_particles(eng);
    xdmf_.time = eng.time();
    xdmf_.n_particles = n_total_;
    xdmf_.radius = xdmf_.velocity = xdmf_.angular_velocity = xdmf_.id = true;
    // row k of /particles/final holds id k (write_by_id): the ids are the Polyvertex
    // connectivity that ParaView's Xdmf3 reader needs to make the balls' cells
    xdmf_.id_is_row = true;

    const std::vector<hsize_t> dk{ts_time_.size()};
    if (!ts_time_.empty()) {
        file_.write("/timeseries/time", ts_time_, dk, "s");
        file_.write("/timeseries/torque", ts_torque_, dk, "N m");
        file_.write("/timeseries/power", ts_power_, dk, "W");
        file_.write("/timeseries/kinetic_energy", ts_kinetic_, dk, "J");
        if (scene_.mill) { // 1: the step before the sample was in a record window
            const std::int64_t per_window = scene_.settle_steps + scene_.record_steps;
            std::vector<std::int64_t> rec(ts_time_.size(), 0);
            for (std::size_t k = 0; k < rec.size(); ++k) {
                const auto step = static_cast<std::int64_t>(std::llround(ts_time_[k] / eng.dt()));
                rec[k] =
                    step > 0 && per_window > 0 && (step - 1) % per_window >= scene_.settle_steps
                        ? 1
                        : 0;
            }
            file_.write("/timeseries/recording", std::span<const std::int64_t>(rec), dk);
        }
    }
    // energy totals by contact kind (whole run and recorded window)
    Ledger& L = eng.ledger();
    std::vector<Real> energies;
    for (int k = 0; k < n_contact_kinds; ++k) {
        energies.push_back(L.impact[static_cast<std::size_t>(k)]);
        energies.push_back(L.abrasion[static_cast<std::size_t>(k)]);
        energies.push_back(L.rec_impact[static_cast<std::size_t>(k)]);
        energies.push_back(L.rec_abrasion[static_cast<std::size_t>(k)]);
        energies.push_back(L.quadrature[static_cast<std::size_t>(k)]);
    }
    energies.push_back(L.rec_drive_work);
    energies.push_back(L.rec_torque_time);
    comm.sum_in_place(energies);
    Real rec_diss = 0;
    for (int k = 0; k < n_contact_kinds; ++k) {
        const std::string g = std::string("/energy/") + kind_names[k];
        file_.attr(g, "impact_J", energies[static_cast<std::size_t>(5 * k)], "J");
        file_.attr(g, "abrasion_J", energies[static_cast<std::size_t>(5 * k + 1)], "J");
        file_.attr(g, "recorded_impact_J", energies[static_cast<std::size_t>(5 * k + 2)], "J");
        file_.attr(g, "recorded_abrasion_J", energies[static_cast<std::size_t>(5 * k + 3)], "J");
        file_.attr(g, "quadrature_J", energies[static_cast<std::size_t>(5 * k + 4)], "J");
        rec_diss += energies[static_cast<std::size_t>(5 * k + 2)] +
                    energies[static_cast<std::size_t>(5 * k + 3)];
    }
    { // Table 8.5: ball-ball against ball-lifter energies of the recorded window
        const std::size_t bb = 5 * kind_ball_ball,
                          bl = 5 * static_cast<std::size_t>(kind_index(geometry::WallKind::lifter));
        const Real ib = energies[bb + 2], il = energies[bl + 2];
        const Real ab = energies[bb + 3], al = energies[bl + 3];
        file_.attr("/energy", "ball_ball_over_ball_lifter_impact", il > 0 ? ib / il : nan);
        file_.attr("/energy", "ball_ball_over_ball_lifter_abrasion", al > 0 ? ab / al : nan);
    }
    const Real rec_drive = energies[energies.size() - 2];
    const Real rec_torque_time = energies[energies.size() - 1];
    const Real rec_time = L.rec_time; // identical on all ranks
    file_.attr("/energy", "initial_kinetic_J", t.e0.kinetic, "J");
    file_.attr("/energy", "final_kinetic_J", t.e1.kinetic, "J");
    file_.attr("/energy", "initial_potential_J", t.e0.potential, "J");
    file_.attr("/energy", "final_potential_J", t.e1.potential, "J");
    file_.attr("/energy", "initial_stored_J", t.e0.stored, "J");
    file_.attr("/energy", "final_stored_J", t.e1.stored, "J");
    file_.attr("/energy", "initial_stored_tangential_J", t.e0.stored_tangential, "J");
    file_.attr("/energy", "final_stored_tangential_J", t.e1.stored_tangential, "J");
    // the balance over the run: drive work = the changes of kinetic, potential and stored energy
    // + impact + abrasion + quadrature - balance_residual_J
    file_.attr("/energy", "drive_work_J", t.e1.drive_work - t.e0.drive_work, "J");
    file_.attr("/energy", "impact_J", t.e1.impact - t.e0.impact, "J");
    file_.attr("/energy", "abrasion_J", t.e1.abrasion - t.e0.abrasion, "J");
    file_.attr("/energy", "quadrature_J", t.e1.quadrature - t.e0.quadrature, "J");
    file_.attr("/energy", "balance_residual_J", energy_balance_residual(t.e0, t.e1), "J");

    const std::string s = "/summary";
    const Real torque = rec_time > 0 ? rec_torque_time / rec_time : 0.0;
    const Real omega = eng.walls().omega();
    file_.attr(s, "torque_Nm", torque, "N m");
    file_.attr(s, "power_W", omega * torque, "W");
    file_.attr(s, "power_from_dissipation_W", rec_time > 0 ? rec_diss / rec_time : 0.0, "W");
    file_.attr(s, "power_from_drive_work_W", rec_time > 0 ? rec_drive / rec_time : 0.0, "W");
    file_.attr(s, "energy_balance_error", energy_balance_error(t.e0, t.e1));
    file_.attr(s, "n_particles", t.n_particles);
    file_.attr(s, "n_steps", t.steps);
    file_.attr(s, "dt_s", eng.dt(), "s");
    file_.attr(s, "critical_dt_s", scene_.dt_scale, "s");
    file_.attr(s, "wall_seconds", t.step_seconds, "s");
    file_.attr(s, "setup_seconds", t.setup_seconds, "s");
    file_.attr(s, "particle_steps_per_second",
               t.step_seconds > 0 ? static_cast<double>(t.n_particles) *
                                        static_cast<double>(t.timed_steps) / t.step_seconds
                                  : 0.0,
               "1/s");
    file_.attr(s, "ranks", static_cast<std::int64_t>(ranks));
    file_.attr(s, "rebuilds", eng.rebuilds());
    file_.attr(s, "time_s", eng.time(), "s");
    file_.attr(s, "recorded_time_s", rec_time, "s");
    file_.attr(s, "case", case_.source.string());
    if (scene_.mill) {
        write_mill(eng);
    } else {
        file_.attr(s, "toe_deg", nan, "deg");
        file_.attr(s, "shoulder_deg", nan, "deg");
    }

    // trace paths: gathered to every rank, sorted by (id, time)
    if (!trace_ids_.empty()) {
        const std::vector<Real> all = comm.all_gatherv(std::span<const Real>(trace_rows_));
        const std::size_t rows = all.size() / 5;
        std::vector<std::size_t> order(rows);
        std::iota(order.begin(), order.end(), 0);
        std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
            return std::pair(all[5 * a], all[5 * a + 1]) < std::pair(all[5 * b], all[5 * b + 1]);
        });
        std::vector<Real> sorted;
        sorted.reserve(all.size());
        for (auto r : order)
            sorted.insert(sorted.end(), all.begin() + 5 * r, all.begin() + 5 * r + 5);
        file_.write("/trace/rows", sorted, {rows, 5}, "id, s, m, m, m");
    }
    write_provenance(file_, provenance_, comm.get());
    if (case_.wear && case_.wear->steps > 0) { // for the life in hours of the screen summary
        if (case_.wear->scaling == io::WearScaling::real_time)
            file_.attr("/wear", "real_time_per_step_s", case_.wear->real_time, "s");
    }
    if (std::abs(energy_balance_error(t.e0, t.e1)) > 0.05)
        warnings_.push_back(
            fmt::format("the energy balance closes to {:.3g} % only: a smaller time step "
                        "(scene.dt_fraction) closes it better",
                        100 * energy_balance_error(t.e0, t.e1)));
    std::string joined;
    for (const auto& wmsg : warnings_) joined += (joined.empty() ? "" : "\n") + wmsg;
    file_.attr(s, "warnings", joined);
    file_.attr(s, "n_warnings", static_cast<std::int64_t>(warnings_.size()));
}

void RunRecorder::set_provenance(Provenance p) {
    provenance_ = std::move(p);
    if (provenance_.case_file.empty()) provenance_.case_file = case_.source;
    if (provenance_.case_text.empty()) provenance_.case_text = read_text(case_.source);
    if (provenance_.started_utc.empty()) provenance_.started_utc = utc_now();
    provenance_.case_resolved = io::resolved_case_toml(case_);
}

std::string RunRecorder::resumed_from(const std::filesystem::path& checkpoint,
                                      const std::string& chain, std::int64_t step, Real time,
                                      const std::string& written_utc) {
    provenance_.resume_chain.clear();
    std::size_t at = 0;
    while (at < chain.size()) {
        const std::size_t nl = std::min(chain.find('\n', at), chain.size());
        if (nl > at) provenance_.resume_chain.push_back(chain.substr(at, nl - at));
        at = nl + 1;
    }
    provenance_.resume_chain.push_back(
        fmt::format("{} (step {}, t = {:.6g} s, written {})", checkpoint.string(), step, time,
                    written_utc.empty() ? "at an unknown time" : written_utc));
    std::string out;
    for (const auto& l : provenance_.resume_chain) out += (out.empty() ? "" : "\n") + l;
    return out;
}

void RunRecorder::write_companions(const std::filesystem::path& h5) const {
    if (!case_.output.xdmf || rank_ != 0) return;
    output::XdmfContent x = xdmf_;
    std::filesystem::path xd = h5;
    xd.replace_extension(".xdmf");
    output::write_xdmf(xd, h5, x);
}

} // namespace mw::sim
