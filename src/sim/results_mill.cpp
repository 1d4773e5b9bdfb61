// Mill results (docs/physics.md §5; docs/output.md): lifter forces by angle with toe and shoulder,
// energy maps per facet and per cell, spectra, position density, charge centre, ball wear.
#include "millwear/core/error.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/sim/ball_wear.hpp"
#include "millwear/sim/morrell.hpp"
#include "millwear/sim/results.hpp"
#include "millwear/sim/wear_life.hpp"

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

std::vector<Real> reduce_spectra(const Ledger& L, const Bookkeeping& b,
                                 const parallel::Comm& comm) {
    std::vector<Real> v;
    if (!b.spectra) return v;
    for (const Spectrum* sp : {&L.spectrum_ball_ball, &L.spectrum_ball_wall}) {
        v.insert(v.end(), sp->counts.begin(), sp->counts.end());
        v.push_back(static_cast<Real>(sp->underflow));
        v.push_back(static_cast<Real>(sp->overflow));
        v.insert(v.end(), sp->energy.begin(), sp->energy.end());
    }
    comm.sum_in_place(v);
    return v;
}

void write_spectra(output::H5File& f, const std::string& group, const Bookkeeping& b,
                   std::span<const Real> reduced) {
    const auto bins = static_cast<std::size_t>(b.spectra_bins);
    if (reduced.size() != 2 * (2 * bins + 2)) return;
    std::vector<Real> edges(bins + 1);
    const Real l0 = std::log(b.spectra_e_min), l1 = std::log(b.spectra_e_max);
    for (std::size_t k = 0; k <= bins; ++k)
        edges[k] = std::exp(l0 + (l1 - l0) * static_cast<Real>(k) / static_cast<Real>(bins));
    f.write(group + "/edges", edges, {bins + 1}, "J");
    std::size_t at = 0;
    for (const char* name : {"ball_ball", "ball_wall"}) {
        std::vector<std::int64_t> counts(bins);
        for (std::size_t k = 0; k < bins; ++k)
            counts[k] = static_cast<std::int64_t>(std::llround(reduced[at + k]));
        const auto under = static_cast<std::int64_t>(std::llround(reduced[at + bins]));
        const auto over = static_cast<std::int64_t>(std::llround(reduced[at + bins + 1]));
        const std::vector<Real> energy(reduced.begin() + static_cast<std::ptrdiff_t>(at + bins + 2),
                                       reduced.begin() +
                                           static_cast<std::ptrdiff_t>(at + 2 * bins + 2));
        at += 2 * bins + 2;
        const std::string p = group + "/" + name;
        f.write(p, std::span<const std::int64_t>(counts), {bins}, "collisions");
        f.write(p + "_energy", energy, {bins}, "J");
        std::int64_t total = under + over;
        for (auto c : counts) total += c;
        // Fig. 8.7: frequency f_i, density d_i = f_i I_i (I_i the bin's geometric centre),
        // cumulative E_i = sum_{k<=i} d_k
        std::vector<Real> freq(bins), dens(bins), cum(bins);
        Real run = 0;
        for (std::size_t k = 0; k < bins; ++k) {
            freq[k] = total > 0 ? static_cast<Real>(counts[k]) / static_cast<Real>(total) : 0;
            dens[k] = freq[k] * std::sqrt(edges[k] * edges[k + 1]);
            run += dens[k];
            cum[k] = run;
        }
        f.write(p + "_frequency", freq, {bins}, "1");
        f.write(p + "_density", dens, {bins}, "J");
        f.write(p + "_cumulative", cum, {bins}, "J");
        f.attr(p, "underflow", under);
        f.attr(p, "overflow", over);
        f.attr(p, "events", total);
    }
}

std::pair<Real, Real> line_fit(std::span<const Real, 5> fit) {
    const Real n = fit[0], den = n * fit[3] - fit[1] * fit[1];
    const Real slope = den != 0 ? (n * fit[4] - fit[1] * fit[2]) / den : nan;
    const Real icpt = n > 0 ? (fit[2] - slope * fit[1]) / n : nan;
    return {icpt, slope};
}

// ---- recording blocks of a wear step's window ---------------------------------------------
//
// The running sums, over the ranks, in this order: the window's drive torque integral [N m s],
// its length [s], the ball-ball and ball-lifter impact and abrasion energies [J], the charge
// centre sums (x, y, mass) [kg m, kg m, kg], the sector-velocity sums (5, line_fit()), then the
// lifter force sums (normal, tangential) [n_lifters * 360] each and the samples per bin
// [n_lifters * 360]. The Ledger's window records restart at each window (reset_window()), the
// recorder's sums run over all windows: a block's values are differences either way.
namespace {

constexpr std::size_t bs_torque = 0, bs_time = 1, bs_energy = 2, bs_charge = 6, bs_fit = 9,
                      bs_lifters = 14;

} // namespace

WindowBlocks::WindowBlocks(std::int64_t blocks, std::int64_t record_steps)
    : blocks_(std::max<std::int64_t>(1, std::min(blocks, record_steps)))
    , record_(record_steps) {}

std::vector<Real> WindowBlocks::sums(Engine& eng, const RunRecorder& rec) const {
    const Ledger& L = eng.ledger();
    const auto bl = static_cast<std::size_t>(kind_index(geometry::WallKind::lifter));
    const auto bb = static_cast<std::size_t>(kind_ball_ball);
    const auto com = rec.charge_sums();
    const auto& fit = rec.kinematics_sums();
    std::vector<Real> v{L.rec_torque_time,
                        0.0,
                        L.rec_impact[bb],
                        L.rec_abrasion[bb],
                        L.rec_impact[bl],
                        L.rec_abrasion[bl],
                        com[0],
                        com[1],
                        com[2]};
    v.insert(v.end(), fit.begin(), fit.end());
    v.insert(v.end(), L.lifter_fn_sum.begin(), L.lifter_fn_sum.end());
    v.insert(v.end(), L.lifter_ft_sum.begin(), L.lifter_ft_sum.end());
    eng.decomposition().comm().sum_in_place(v);
    // the same on every rank: not summed
    v[bs_time] = L.rec_time;
    v.insert(v.end(), L.lifter_samples.begin(), L.lifter_samples.end());
    return v;
}

void WindowBlocks::start(Engine& eng, const RunRecorder& rec) {
    const MillWalls* mill = eng.walls().mill();
    n_lifters_ = mill ? eng.ledger().n_lifters : 0;
    omega_ = eng.walls().omega();
    at_start_ = sums(eng, rec);
    at_block_ = at_start_;
    values_.clear();
}

void WindowBlocks::step(Engine& eng, const RunRecorder& rec, std::int64_t j, Real force_threshold) {
    const auto booked = static_cast<std::int64_t>(values_.size() / kAgeScalars.size());
    if (booked >= blocks_ || j != (booked + 1) * record_ / blocks_) return;
    const std::vector<Real> now = sums(eng, rec);
    if (at_block_.size() != now.size())
        throw RunFailure("recording blocks: the running sums changed size within a window");
    std::vector<Real> d(now.size());
    for (std::size_t q = 0; q < d.size(); ++q) d[q] = now[q] - at_block_[q];
    std::array<Real, kAgeScalars.size()> b{};
    const Real len = now[bs_time] - at_block_[bs_time];
    b[0] = len > 0 ? omega_ * d[bs_torque] / len : nan;
    // toe and shoulder of the block's force curves (/summary's rule on a shorter record)
    b[1] = b[2] = nan;
    const auto nb = static_cast<std::size_t>(n_lifters_) * 360;
    if (nb > 0 && d.size() == bs_lifters + 3 * nb) {
        std::vector<Real> fn(nb), ft(nb);
        std::vector<std::int64_t> samples(nb);
        for (std::size_t q = 0; q < nb; ++q) {
            samples[q] = static_cast<std::int64_t>(std::llround(d[bs_lifters + 2 * nb + q]));
            const auto c = static_cast<Real>(samples[q]);
            fn[q] = samples[q] > 0 ? d[bs_lifters + q] / c : nan;
            ft[q] = samples[q] > 0 ? d[bs_lifters + nb + q] / c : nan;
        }
        const LifterAngles la =
            lifter_angles(fn, ft, samples, n_lifters_, force_threshold, omega_ * len / (2 * pi));
        b[1] = la.toe_mean;
        b[2] = la.shoulder_mean;
    }
    b[3] = charge_angle_deg(d[bs_charge], d[bs_charge + 1], d[bs_charge + 2]);
    std::tie(b[4], b[5]) = line_fit(std::span<const Real, 5>(d.data() + bs_fit, 5));
    for (std::size_t e = 0; e < 4; ++e) b[kAgeFirstEnergy + e] = d[bs_energy + e];
    values_.insert(values_.end(), b.begin(), b.end());
    at_block_ = now;
}

AgeRow WindowBlocks::row(const WindowSummary& ws, std::vector<Real> spectra) const {
    AgeRow r;
    constexpr std::size_t ns = kAgeScalars.size();
    r.blocks = static_cast<std::int64_t>(values_.size() / ns);
    r.per_block = values_;
    r.spectra = std::move(spectra);
    r.value[0] = ws.power;
    r.value[1] = ws.toe_mean;
    r.value[2] = ws.shoulder_mean;
    if (at_block_.size() == at_start_.size() && at_block_.size() > bs_lifters) {
        std::array<Real, bs_lifters> d{};
        for (std::size_t q = 0; q < d.size(); ++q) d[q] = at_block_[q] - at_start_[q];
        r.value[3] = charge_angle_deg(d[bs_charge], d[bs_charge + 1], d[bs_charge + 2]);
        std::tie(r.value[4], r.value[5]) = line_fit(std::span<const Real, 5>(d.data() + bs_fit, 5));
    }
    // the energies: the sum of the blocks' (the window's total)
    for (std::size_t e = kAgeFirstEnergy; e < ns; ++e) {
        Real sum = 0;
        for (std::int64_t k = 0; k < r.blocks; ++k)
            sum += values_[static_cast<std::size_t>(k) * ns + e];
        r.value[e] = r.blocks > 0 ? sum : nan;
    }
    std::vector<Real> col(static_cast<std::size_t>(r.blocks));
    for (std::size_t s = 0; s < ns; ++s) {
        int finite = 0;
        for (std::int64_t k = 0; k < r.blocks; ++k) {
            Real x = values_[static_cast<std::size_t>(k) * ns + s];
            if (s >= kAgeFirstEnergy) x *= static_cast<Real>(r.blocks);
            col[static_cast<std::size_t>(k)] = x;
            finite += std::isfinite(x) ? 1 : 0;
        }
        Real sd = nan;
        (void)mean_finite(col, &sd);
        r.sd[s] = finite >= 2 ? sd : nan;
    }
    return r;
}

std::vector<Real> WindowBlocks::pack() const {
    std::vector<Real> v{static_cast<Real>(blocks_), static_cast<Real>(record_),
                        static_cast<Real>(n_lifters_), omega_};
    for (const auto* a : {&at_start_, &at_block_, &values_}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    return v;
}

void WindowBlocks::unpack(std::span<const Real> v, const std::string& source) {
    if (v.empty()) return;
    auto bad = [&] {
        throw InputError(source, "output.blocks",
                         "the checkpoint's recording blocks do not match this case");
    };
    if (v.size() < 4 || static_cast<std::int64_t>(v[0]) != blocks_ ||
        static_cast<std::int64_t>(v[1]) != record_)
        bad();
    n_lifters_ = static_cast<int>(v[2]);
    omega_ = v[3];
    std::size_t at = 4;
    for (auto* a : {&at_start_, &at_block_, &values_}) {
        if (at >= v.size()) bad();
        const auto n = static_cast<std::size_t>(v[at++]);
        if (at + n > v.size()) bad();
        a->assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                  v.begin() + static_cast<std::ptrdiff_t>(at + n));
        at += n;
    }
}

void RunRecorder::write_liner_record() {
    const LinerRecord& r = scene_.liner;
    const std::string s = "/summary";
    if (!r.lifters_from.empty()) {
        file_.attr(s, "lifters_from", r.lifters_from);
        file_.attr(s, "lifters_from_step", r.from_step);
    }
    file_.attr(s, "start_service_hours", r.start_service_hours, "h");
    if (!r.operators.empty()) {
        std::string ops;
        for (const auto& o : r.operators) ops += (ops.empty() ? "" : "; ") + o;
        file_.attr(s, "lifter_operators", ops);
        file_.attr(s, "lifter_volume_as_read_m3", r.lifter_volume_as_read, "m^3");
    }
    file_.attr(s, "lifter_volume_m3", r.lifter_volume, "m^3");
    if (r.filling > 0) {
        file_.attr(s, "filling", r.filling);
        file_.attr(s, "filling_reference",
                   std::string(r.hold_filling ? "free volume" : "shell volume"));
        file_.attr(s, "shell_volume_m3", r.shell_volume, "m^3");
        file_.attr(s, "free_volume_m3", r.shell_volume - r.lifter_volume, "m^3");
        file_.attr(s, "balls_of_shell_volume", r.balls_of_shell_volume);
        if (r.balls_as_read >= 0) file_.attr(s, "balls_as_read", r.balls_as_read);
    }
}

void RunRecorder::write_mill(Engine& eng) {
    const MillWalls* mill = eng.walls().mill();
    if (mill == nullptr) return;
    const MillWalls& mw_ = *mill;
    const liner::MillLiner& liner = mw_.liner;
    const int nl = liner.n_lifters();
    const Real thr = case_.output.force_threshold;
    const WindowSummary w = summarise_window(eng, thr);
    const parallel::Comm& comm = eng.decomposition().comm();
    Ledger& L = eng.ledger();

    // ---- lifter forces by angle, toe and shoulder ---------------------------------------
    if (!w.force_normal.empty()) {
        std::vector<Real> angle(360), mean_n(360), sd_n(360), mean_t(360), sd_t(360);
        for (int d = 0; d < 360; ++d) {
            const auto ud = static_cast<std::size_t>(d);
            angle[ud] = d + 0.5;
            std::vector<Real> col_n(static_cast<std::size_t>(nl)), col_t(col_n.size());
            for (int k = 0; k < nl; ++k) {
                col_n[static_cast<std::size_t>(k)] =
                    w.force_normal[static_cast<std::size_t>(k * 360 + d)];
                col_t[static_cast<std::size_t>(k)] =
                    w.force_tangential[static_cast<std::size_t>(k * 360 + d)];
            }
            mean_n[ud] = mean_finite(col_n, &sd_n[ud]);
            mean_t[ud] = mean_finite(col_t, &sd_t[ud]);
        }
        const auto nlh = static_cast<hsize_t>(nl);
        file_.write("/lifters/angle_deg", angle, {360}, "deg");
        file_.write("/lifters/force_normal", w.force_normal, {nlh, 360}, "N");
        file_.write("/lifters/force_tangential", w.force_tangential, {nlh, 360}, "N");
        file_.write("/lifters/force_magnitude", w.force_magnitude, {nlh, 360}, "N");
        file_.write("/lifters/force_normal_per_contact", w.force_normal_per_contact, {nlh, 360},
                    "N");
        file_.write("/lifters/force_tangential_per_contact", w.force_tangential_per_contact,
                    {nlh, 360}, "N");
        file_.write("/lifters/force_normal_mean", mean_n, {360}, "N");
        file_.write("/lifters/force_normal_sd", sd_n, {360}, "N");
        file_.write("/lifters/force_tangential_mean", mean_t, {360}, "N");
        file_.write("/lifters/force_tangential_sd", sd_t, {360}, "N");
        const auto& cnt = eng.ledger().lifter_samples;
        std::vector<std::int64_t> c64(cnt.begin(), cnt.end());
        file_.write("/lifters/samples", std::span<const std::int64_t>(c64), {nlh, 360}, "steps");
        file_.write("/lifters/toe_deg", w.angles.toe, {nlh}, "deg");
        file_.write("/lifters/shoulder_deg", w.angles.shoulder, {nlh}, "deg");
        file_.attr("/lifters", "force_threshold_N", thr, "N");
    }
    const LifterAngles& la = w.angles;
    if (!la.pooled_normal.empty()) {
        file_.write("/lifters/force_normal_pooled", la.pooled_normal, {360}, "N");
        file_.write("/lifters/force_tangential_pooled", la.pooled_tangential, {360}, "N");
    }
    file_.attr("/summary", "toe_deg", la.toe_mean, "deg");
    file_.attr("/summary", "shoulder_deg", la.shoulder_mean, "deg");
    // "lifters": circular mean over the lifters that passed both; "pooled": a short record
    file_.attr("/summary", "toe_shoulder_from", la.source);
    file_.attr("/summary", "toe_shoulder_lifters", static_cast<std::int64_t>(la.toe_lifters.count));
    file_.attr("/summary", "n_lifters", static_cast<std::int64_t>(nl));
    file_.attr("/summary", "toe_pooled_deg", la.toe_pooled, "deg");
    file_.attr("/summary", "shoulder_pooled_deg", la.shoulder_pooled, "deg");
    file_.attr("/summary", "toe_earliest_deg", la.toe_lifters.earliest, "deg");
    file_.attr("/summary", "toe_latest_deg", la.toe_lifters.latest, "deg");
    file_.attr("/summary", "shoulder_earliest_deg", la.shoulder_lifters.earliest, "deg");
    file_.attr("/summary", "shoulder_latest_deg", la.shoulder_lifters.latest, "deg");
    warnings_.insert(warnings_.end(), la.warnings.begin(), la.warnings.end());
    { // Morrell's net power from this run's toe and shoulder, beside the DEM's
        const ParticleStore& p = eng.particles();
        std::vector<Real> mv{0.0, 0.0}; // ball mass, ball volume
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            mv[0] += mass_of(p, i);
            mv[1] += ball_volume(p.radius[i]);
        }
        comm.sum_in_place(mv);
        const Real R = 0.5 * case_.mill->diameter, len = case_.mill->length;
        const Real vol = pi * R * R * len;
        // J as the case gives it, else from the balls with the case's bed porosity
        const Real porosity = case_.charge ? case_.charge->porosity : io::ChargeSpec{}.porosity;
        const Real J = case_.charge && case_.charge->filling ? *case_.charge->filling
                                                             : mv[1] / ((1 - porosity) * vol);
        MorrellInput in;
        in.length = len;
        in.radius = R;
        in.rev_per_s = scene_.rpm / 60;
        in.filling = J;
        in.density = J > 0 ? mv[0] / (J * vol) : 0.0;
        in.toe_deg = la.toe_mean;
        in.shoulder_deg = la.shoulder_mean;
        in.gravity = std::hypot(case_.scene.gravity[0], case_.scene.gravity[1]);
        const MorrellPower m = morrell_power(in);
        file_.attr("/summary", "power_morrell_W", m.power, "W");
        file_.attr("/summary", "morrell_filling", J);
        file_.attr("/summary", "morrell_charge_density_kg_m3", in.density, "kg/m^3");
        file_.attr("/summary", "morrell_active_fraction", m.beta);
        file_.attr("/summary", "morrell_inner_radius_m", m.r_i, "m");
        file_.attr("/summary", "morrell_z", m.z);
        file_.attr("/summary", "morrell_toe_rad", m.theta_t, "rad");
        file_.attr("/summary", "morrell_shoulder_rad", m.theta_s, "rad");
    }
    if (scene_.revolution_time > 0) { // what this run did, whatever the case file says
        file_.attr("/summary", "settle_revolutions",
                   static_cast<Real>(scene_.settle_steps) * eng.dt() / scene_.revolution_time);
        file_.attr("/summary", "record_revolutions",
                   static_cast<Real>(scene_.record_steps) * eng.dt() / scene_.revolution_time);
    }
    file_.attr("/summary", "rpm", scene_.rpm, "rev/min");
    file_.attr("/summary", "fraction_critical", scene_.rpm / scene_.critical_rpm);
    file_.attr("/summary", "omega_rad_s", scene_.omega, "rad/s");
    write_liner_record();

    // ---- energy maps per facet and per cell ---------------------------------------------
    const int nf = liner.n_facets();
    if (!w.facet_impact.empty()) {
        const auto nfh = static_cast<hsize_t>(nf);
        std::vector<std::int64_t> lifter(static_cast<std::size_t>(nf)), cell(2 * lifter.size());
        std::vector<Real> area(static_cast<std::size_t>(nf));
        for (int f = 0; f < nf; ++f) {
            const auto info = liner.facet(f);
            lifter[static_cast<std::size_t>(f)] = info.lifter;
            cell[2 * static_cast<std::size_t>(f)] = info.i;
            cell[2 * static_cast<std::size_t>(f) + 1] = info.j;
            area[static_cast<std::size_t>(f)] = info.area;
        }
        file_.write("/facets/impact_energy", w.facet_impact, {nfh}, "J");
        file_.write("/facets/abrasion_energy", w.facet_abrasion, {nfh}, "J");
        file_.write("/facets/lifter", std::span<const std::int64_t>(lifter), {nfh});
        file_.write("/facets/cell", std::span<const std::int64_t>(cell), {nfh, 2});
        file_.write("/facets/area", area, {nfh}, "m^2");
        std::vector<Real> ia(area.size()), aa(area.size());
        for (std::size_t f = 0; f < area.size(); ++f) {
            ia[f] = area[f] > 0 ? w.facet_impact[f] / area[f] : 0.0;
            aa[f] = area[f] > 0 ? w.facet_abrasion[f] / area[f] : 0.0;
        }
        file_.write("/facets/impact_energy_per_area", ia, {nfh}, "J/m^2");
        file_.write("/facets/abrasion_energy_per_area", aa, {nfh}, "J/m^2");

        const liner::LifterGrid& g = liner.grid();
        if (!w.cell_impact.empty()) {
            const std::size_t nm = w.cell_impact.size();
            std::vector<Real> mi2(nm), ma2(nm);
            for (std::size_t q = 0; q < nm; ++q) {
                mi2[q] = w.cell_area[q] > 0 ? w.cell_impact[q] / w.cell_area[q] : 0.0;
                ma2[q] = w.cell_area[q] > 0 ? w.cell_abrasion[q] / w.cell_area[q] : 0.0;
            }
            const auto nh = static_cast<hsize_t>(w.n), mh = static_cast<hsize_t>(w.m);
            file_.write("/cells/s_nodes", g.s_nodes, {nh + 1}, "m");
            file_.write("/cells/z_nodes", g.z_nodes, {mh + 1}, "m");
            file_.write("/cells/height", g.h, {nh + 1, mh + 1}, "m");
            file_.write("/cells/impact_energy", w.cell_impact, {nh, mh}, "J");
            file_.write("/cells/abrasion_energy", w.cell_abrasion, {nh, mh}, "J");
            file_.write("/cells/impact_energy_per_area", mi2, {nh, mh}, "J/m^2");
            file_.write("/cells/abrasion_energy_per_area", ma2, {nh, mh}, "J/m^2");
            file_.write("/cells/area", w.cell_area, {nh, mh}, "m^2");
            file_.write("/cells/impact_energy_by_lifter", w.cell_impact_by_lifter,
                        {static_cast<hsize_t>(nl), nh, mh}, "J");
            file_.write("/cells/abrasion_energy_by_lifter", w.cell_abrasion_by_lifter,
                        {static_cast<hsize_t>(nl), nh, mh}, "J");
            file_.attr("/cells", "flank_impact_energy_J", w.flank_impact, "J");
            file_.attr("/cells", "flank_abrasion_energy_J", w.flank_abrasion, "J");
            // per axial cell, leading flank then trailing: what `millwear wear` folds into the
            // end cells
            file_.write("/cells/flank_impact_energy", w.flank_impact_by_cell, {2, mh}, "J");
            file_.write("/cells/flank_abrasion_energy", w.flank_abrasion_by_cell, {2, mh}, "J");
        }
        // the lifter surface in the lab frame at the end, for ParaView (facet order = /facets)
        geometry::SurfaceMesh mesh = liner.lifters_mesh(mw_.rotation0 + mw_.omega * eng.time());
        std::vector<Real> verts = mesh.vertices();
        std::vector<std::int64_t> tris;
        for (const auto& t : mesh.triangles())
            for (int q = 0; q < 3; ++q) tris.push_back(t[static_cast<std::size_t>(q)]);
        const auto& st = liner.static_walls();
        for (int q = 0; q < st.n_meshes(); ++q) {
            const auto base = static_cast<std::int64_t>(verts.size() / 3);
            const auto& sm = st.mesh(q);
            verts.insert(verts.end(), sm.vertices().begin(), sm.vertices().end());
            for (const auto& t : sm.triangles())
                for (int c = 0; c < 3; ++c) tris.push_back(base + t[static_cast<std::size_t>(c)]);
        }
        if (static_cast<int>(tris.size() / 3) == nf) {
            file_.write("/mesh/vertices", verts, {verts.size() / 3, 3}, "m");
            file_.write("/mesh/triangles", std::span<const std::int64_t>(tris),
                        {tris.size() / 3, 3});
            xdmf_.n_vertices = static_cast<std::int64_t>(verts.size() / 3);
            xdmf_.n_triangles = static_cast<std::int64_t>(tris.size() / 3);
            xdmf_.impact_energy = xdmf_.abrasion_energy = true;
            xdmf_.impact_energy_per_area = xdmf_.abrasion_energy_per_area = true;
        }
    }

    // ---- collision-event spectra -------------------------------------------------------
    if (eng.config().book.spectra)
        write_spectra(file_, "/spectra", eng.config().book,
                      reduce_spectra(L, eng.config().book, comm));

    // ---- position density and charge centre --------------------------------------------
    if (!pdp_counts_.empty()) {
        std::vector<Real> counts = pdp_counts_;
        comm.sum_in_place(counts);
        const Real total = std::accumulate(counts.begin(), counts.end(), 0.0);
        std::vector<Real> dens(counts.size());
        for (std::size_t k = 0; k < counts.size(); ++k) dens[k] = total > 0 ? counts[k] / total : 0;
        std::vector<Real> xe(static_cast<std::size_t>(pdp_nx_) + 1),
            ye(static_cast<std::size_t>(pdp_ny_) + 1);
        for (std::size_t k = 0; k < xe.size(); ++k)
            xe[k] = -pdp_half_ + 2 * pdp_half_ * static_cast<Real>(k) / pdp_nx_;
        for (std::size_t k = 0; k < ye.size(); ++k)
            ye[k] = -pdp_half_ + 2 * pdp_half_ * static_cast<Real>(k) / pdp_ny_;
        const auto nx = static_cast<hsize_t>(pdp_nx_), ny = static_cast<hsize_t>(pdp_ny_);
        file_.write("/pdp/counts", counts, {nx, ny}, "samples");
        file_.write("/pdp/density", dens, {nx, ny}, "fraction");
        file_.write("/pdp/x_edges", xe, {nx + 1}, "m");
        file_.write("/pdp/y_edges", ye, {ny + 1}, "m");
        std::vector<Real> com{com_x_, com_y_, com_w_};
        comm.sum_in_place(com);
        if (com[2] > 0) {
            const Real cx = com[0] / com[2], cy = com[1] / com[2];
            const Real ang = liner::mill_angle(cx, cy) * 180.0 / pi;
            file_.attr("/charge", "centre_of_mass_x_m", cx, "m");
            file_.attr("/charge", "centre_of_mass_y_m", cy, "m");
            file_.attr("/charge", "centre_of_mass_angle_deg", ang, "deg");
            file_.attr("/charge", "centre_of_mass_radius_m", std::hypot(cx, cy), "m");
        }
    }

    // ---- tangential velocity against radius in the sector about 6 o'clock ---------------
    if (!kin_count_.empty()) {
        std::vector<Real> cnt = kin_count_, vs = kin_vsum_;
        std::vector<Real> fit(kin_fit_.begin(), kin_fit_.end());
        comm.sum_in_place(cnt);
        comm.sum_in_place(vs);
        comm.sum_in_place(fit);
        std::vector<Real> rc(cnt.size()), vm(cnt.size());
        for (std::size_t b = 0; b < cnt.size(); ++b) {
            rc[b] = (static_cast<Real>(b) + 0.5) * kin_R_ / static_cast<Real>(cnt.size());
            vm[b] = cnt[b] > 0 ? vs[b] / cnt[b] : nan;
        }
        const auto nb = static_cast<hsize_t>(cnt.size());
        file_.write("/kinematics/radius", rc, {nb}, "m");
        file_.write("/kinematics/tangential_velocity", vm, {nb}, "m/s");
        file_.write("/kinematics/samples", cnt, {nb}, "samples");
        const auto [icpt, slope] = line_fit(std::span<const Real, 5>(fit.data(), 5));
        file_.attr("/kinematics", "sector_from_deg", kin_lo_ * 180 / pi, "deg");
        file_.attr("/kinematics", "sector_to_deg", kin_hi_ * 180 / pi, "deg");
        file_.attr("/kinematics", "fit_slope_per_s", slope, "1/s");
        file_.attr("/kinematics", "fit_intercept_m_s", icpt, "m/s");
        // where the fitted line crosses zero: the radius of the charge's "neutral" surface
        file_.attr("/kinematics", "zero_velocity_radius_m", slope != 0 ? -icpt / slope : nan, "m");
    }

    // ---- ball wear per size class (App. L) -----------------------------------------------
    // the energies the engine booked per size class, over the balls each class now holds
    if (!L.ball_impact.empty()) { // one sum per scene_.class_diameters (Bookkeeping)
        const ParticleStore& p = eng.particles();
        const std::size_t nc = scene_.class_diameters.size();
        std::vector<Real> acc(3 * nc, 0.0);
        for (std::size_t i = 0; i < p.n_owned; ++i)
            acc[3 * contact::nearest_ball_class(scene_.class_diameters, p.radius[i])] += 1;
        for (std::size_t k = 0; k < nc; ++k) {
            acc[3 * k + 1] = L.ball_impact[k];
            acc[3 * k + 2] = L.ball_abrasion[k];
        }
        comm.sum_in_place(acc);
        std::vector<Real> count(nc), imp(nc), abr(nc);
        for (std::size_t k = 0; k < nc; ++k) {
            count[k] = acc[3 * k];
            imp[k] = acc[3 * k] > 0 ? acc[3 * k + 1] / acc[3 * k] : 0;
            abr[k] = acc[3 * k] > 0 ? acc[3 * k + 2] / acc[3 * k] : 0;
        }
        file_.write("/balls/diameter", scene_.class_diameters, {nc}, "m");
        file_.write("/balls/count", count, {nc}, "balls");
        file_.write("/balls/impact_energy_per_ball", imp, {nc}, "J");
        file_.write("/balls/abrasion_energy_per_ball", abr, {nc}, "J");
        write_ball_wear(file_, scene_.class_diameters, count, imp, abr); // per area, volume
    }
}

} // namespace mw::sim
