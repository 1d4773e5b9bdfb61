#include "millwear/sim/results.hpp"

#include "millwear/core/error.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/output/xdmf.hpp"

#include <fmt/format.h>

#include "reduce.hpp"
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace mw::sim {

double comm_max(MPI_Comm comm, double v) {
    double out = v;
    MPI_Allreduce(&v, &out, 1, MPI_DOUBLE, MPI_MAX, comm);
    return out;
}

namespace {

constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();

} // namespace

Real energy_balance_error(const EnergyState& e0, const EnergyState& e1) {
    const Real mech0 = e0.kinetic + e0.potential + e0.stored;
    const Real mech1 = e1.kinetic + e1.potential + e1.stored;
    const Real residual =
        (mech1 - mech0) + (e1.dissipated - e0.dissipated) - (e1.drive_work - e0.drive_work);
    const Real scale =
        std::max({std::abs(e1.drive_work - e0.drive_work), std::abs(e1.dissipated - e0.dissipated),
                  std::abs(e0.kinetic + e0.stored), 1e-300});
    return residual / scale;
}

std::pair<Real, Real> toe_and_shoulder(std::span<const Real> f, Real threshold) {
    // A per-degree curve over a few revolutions is noisy: a gap of up to `gap` degrees below the
    // threshold inside the loaded arc does not end it, and the toe must start a run of at least
    // `run` degrees above it.
    constexpr int gap = 5, run = 3;
    const int n = static_cast<int>(f.size());
    if (n != 360) return {nan, nan};
    auto above = [&](int deg) {
        const Real v = f[static_cast<std::size_t>(((deg % 360) + 360) % 360)];
        return std::isfinite(v) && v > threshold;
    };
    int toe = -1;
    for (int d = 90; d < 90 + 360 && toe < 0; ++d) {
        bool ok = true;
        for (int q = 0; q < run && ok; ++q) ok = above(d + q);
        if (ok) toe = d;
    }
    if (toe < 0) return {nan, nan};
    int last = toe;
    for (int d = toe + 1, below = 0; d < toe + 360; ++d) {
        if (above(d)) {
            last = d;
            below = 0;
        } else if (++below > gap) {
            break;
        }
    }
    return {std::fmod(toe + 0.5, 360.0), std::fmod(last + 0.5, 360.0)};
}

RunRecorder::RunRecorder(const io::CaseSpec& c, const Scene& s, Engine& eng, output::H5File& file)
    : case_(c)
    , scene_(s)
    , file_(file) {
    n_total_ = eng.global_count();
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
        // the sector of Figs. 8.2/8.6: a 10-degree wedge about 6 o'clock, through the charge
        kin_lo_ = 175.0 * pi / 180;
        kin_hi_ = 185.0 * pi / 180;
        kin_R_ = 0.5 * c.mill->diameter;
        kin_count_.assign(kin_bins_, 0.0);
        kin_vsum_.assign(kin_bins_, 0.0);
    }
    trace_ids_ = c.output.trace_ids;
    std::sort(trace_ids_.begin(), trace_ids_.end());
}

void RunRecorder::sample(Engine& eng, bool initial) {
    const std::int64_t step = eng.step_count();
    const MPI_Comm comm = eng.comm();
    const ParticleStore& p = eng.particles();
    if (case_.output.timeseries_every > 0 && step % case_.output.timeseries_every == 0) {
        Real v[2] = {eng.ledger().torque_now, integrate::kinetic_energy(p)};
        MPI_Allreduce(MPI_IN_PLACE, v, 2, MPI_DOUBLE, MPI_SUM, comm);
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

void RunRecorder::set_state(const State& st) {
    const auto n = st.series.empty() ? std::size_t{0} : static_cast<std::size_t>(st.series[0]);
    const std::size_t nk = kin_count_.size();
    if (st.series.size() != 1 + 4 * n ||
        st.local.size() != pdp_counts_.size() + 3 + 2 * nk + kin_fit_.size())
        throw InputError("<checkpoint>", "recorder", "sampler sizes do not match this case");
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
    const MPI_Comm comm = eng.comm();
    int ranks = 1;
    MPI_Comm_size(comm, &ranks);
    write_particles(eng);
    xdmf_.time = eng.time();
    xdmf_.n_particles = n_total_;
    xdmf_.radius = xdmf_.velocity = xdmf_.angular_velocity = xdmf_.id = true;

    const std::vector<hsize_t> dk{ts_time_.size()};
    if (!ts_time_.empty()) {
        file_.write("/timeseries/time", ts_time_, dk, "s");
        file_.write("/timeseries/torque", ts_torque_, dk, "N m");
        file_.write("/timeseries/power", ts_power_, dk, "W");
        file_.write("/timeseries/kinetic_energy", ts_kinetic_, dk, "J");
    }
    // energy totals by contact kind (whole run and recorded window)
    Ledger& L = eng.ledger();
    std::vector<Real> energies;
    for (int k = 0; k < n_contact_kinds; ++k) {
        energies.push_back(L.impact[static_cast<std::size_t>(k)]);
        energies.push_back(L.abrasion[static_cast<std::size_t>(k)]);
        energies.push_back(L.rec_impact[static_cast<std::size_t>(k)]);
        energies.push_back(L.rec_abrasion[static_cast<std::size_t>(k)]);
    }
    energies.push_back(L.rec_drive_work);
    energies.push_back(L.rec_torque_time);
    sum_all(comm, energies);
    Real rec_diss = 0;
    for (int k = 0; k < n_contact_kinds; ++k) {
        const std::string g = std::string("/energy/") + kind_names[k];
        file_.attr(g, "impact_J", energies[static_cast<std::size_t>(4 * k)], "J");
        file_.attr(g, "abrasion_J", energies[static_cast<std::size_t>(4 * k + 1)], "J");
        file_.attr(g, "recorded_impact_J", energies[static_cast<std::size_t>(4 * k + 2)], "J");
        file_.attr(g, "recorded_abrasion_J", energies[static_cast<std::size_t>(4 * k + 3)], "J");
        rec_diss += energies[static_cast<std::size_t>(4 * k + 2)] +
                    energies[static_cast<std::size_t>(4 * k + 3)];
    }
    { // Table 8.5: ball-ball against ball-lifter energies of the recorded window
        const std::size_t bb = 4 * kind_ball_ball,
                          bl = 4 * static_cast<std::size_t>(kind_index(geometry::WallKind::lifter));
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
    file_.attr("/energy", "dissipated_J", t.e1.dissipated - t.e0.dissipated, "J");
    file_.attr("/energy", "drive_work_J", t.e1.drive_work - t.e0.drive_work, "J");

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
        int nloc = static_cast<int>(trace_rows_.size());
        std::vector<int> counts(static_cast<std::size_t>(ranks)), displs(counts.size(), 0);
        MPI_Allgather(&nloc, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
        std::partial_sum(counts.begin(), counts.end() - 1, displs.begin() + 1);
        std::vector<Real> all(static_cast<std::size_t>(displs.back() + counts.back()));
        MPI_Allgatherv(trace_rows_.data(), nloc, MPI_DOUBLE, all.data(), counts.data(),
                       displs.data(), MPI_DOUBLE, comm);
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
}

void RunRecorder::write_companions(const std::filesystem::path& h5) const {
    if (!case_.output.xdmf) return;
    int rank = 0;
    MPI_Comm_rank(file_.comm(), &rank);
    if (rank != 0) return;
    output::XdmfContent x = xdmf_;
    std::filesystem::path xd = h5;
    xd.replace_extension(".xdmf");
    output::write_xdmf(xd, h5, x);
}

} // namespace mw::sim
