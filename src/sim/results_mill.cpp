// Mill results (PHYSICS.md §5; INTERFACE.md): lifter forces by angle with toe and shoulder,
// energy maps per facet and per cell, spectra, position density, charge centre, ball wear.
#include "millwear/sim/results.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace mw::sim {
namespace {

constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();

void sum_all(MPI_Comm comm, std::vector<Real>& v) {
    if (!v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_DOUBLE, MPI_SUM,
                      comm);
}
void sum_all(MPI_Comm comm, std::vector<std::int64_t>& v) {
    if (!v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), static_cast<int>(v.size()), MPI_INT64_T, MPI_SUM,
                      comm);
}

Real mean_finite(std::span<const Real> v, Real* sd = nullptr) {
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

} // namespace

void RunRecorder::write_mill(Engine& eng) {
    const MPI_Comm comm = eng.comm();
    const MillWalls* mill = eng.walls().mill();
    if (mill == nullptr) return;
    const MillWalls& mw_ = *mill;
    const liner::MillLiner& liner = mw_.liner;
    Ledger& L = eng.ledger();
    const int nl = liner.n_lifters();

    // ---- lifter forces by angle, toe and shoulder ---------------------------------------
    std::vector<Real> toe(static_cast<std::size_t>(nl), nan), sh(static_cast<std::size_t>(nl), nan);
    if (L.n_lifters > 0) {
        std::vector<Real> fn = L.lifter_fn_sum, ft = L.lifter_ft_sum;
        sum_all(comm, fn);
        sum_all(comm, ft);
        const std::vector<std::int64_t>& cnt = L.lifter_samples; // identical on every rank
        for (std::size_t k = 0; k < fn.size(); ++k) {
            fn[k] = cnt[k] > 0 ? fn[k] / static_cast<Real>(cnt[k]) : nan;
            ft[k] = cnt[k] > 0 ? ft[k] / static_cast<Real>(cnt[k]) : nan;
        }
        std::vector<Real> angle(360), mean_n(360), sd_n(360), mean_t(360), sd_t(360);
        for (int d = 0; d < 360; ++d) {
            angle[static_cast<std::size_t>(d)] = d + 0.5;
            std::vector<Real> col_n(static_cast<std::size_t>(nl)), col_t(col_n.size());
            for (int k = 0; k < nl; ++k) {
                col_n[static_cast<std::size_t>(k)] = fn[static_cast<std::size_t>(k * 360 + d)];
                col_t[static_cast<std::size_t>(k)] = ft[static_cast<std::size_t>(k * 360 + d)];
            }
            mean_n[static_cast<std::size_t>(d)] = mean_finite(col_n, &sd_n[static_cast<std::size_t>(d)]);
            mean_t[static_cast<std::size_t>(d)] = mean_finite(col_t, &sd_t[static_cast<std::size_t>(d)]);
        }
        const Real thr = case_.output.force_threshold;
        for (int k = 0; k < nl; ++k) {
            const auto [a, b] = toe_and_shoulder(
                std::span<const Real>(fn).subspan(static_cast<std::size_t>(k) * 360, 360), thr);
            toe[static_cast<std::size_t>(k)] = a;
            sh[static_cast<std::size_t>(k)] = b;
        }
        const auto nlh = static_cast<hsize_t>(nl);
        file_.write("/lifters/angle_deg", angle, {360}, "deg");
        file_.write("/lifters/force_normal", fn, {nlh, 360}, "N");
        file_.write("/lifters/force_tangential", ft, {nlh, 360}, "N");
        file_.write("/lifters/force_normal_mean", mean_n, {360}, "N");
        file_.write("/lifters/force_normal_sd", sd_n, {360}, "N");
        file_.write("/lifters/force_tangential_mean", mean_t, {360}, "N");
        file_.write("/lifters/force_tangential_sd", sd_t, {360}, "N");
        std::vector<std::int64_t> c64(cnt.begin(), cnt.end());
        file_.write("/lifters/samples", std::span<const std::int64_t>(c64), {nlh, 360}, "steps");
        file_.write("/lifters/toe_deg", toe, {nlh}, "deg");
        file_.write("/lifters/shoulder_deg", sh, {nlh}, "deg");
        file_.attr("/lifters", "force_threshold_N", thr, "N");
    }
    auto minmax = [](const std::vector<Real>& v) {
        Real lo = nan, hi = nan;
        for (Real x : v)
            if (std::isfinite(x)) {
                lo = std::isfinite(lo) ? std::min(lo, x) : x;
                hi = std::isfinite(hi) ? std::max(hi, x) : x;
            }
        return std::pair(lo, hi);
    };
    const auto [toe_lo, toe_hi] = minmax(toe);
    const auto [sh_lo, sh_hi] = minmax(sh);
    file_.attr("/summary", "toe_deg", mean_finite(toe), "deg");
    file_.attr("/summary", "shoulder_deg", mean_finite(sh), "deg");
    file_.attr("/summary", "toe_earliest_deg", toe_lo, "deg");
    file_.attr("/summary", "toe_latest_deg", toe_hi, "deg");
    file_.attr("/summary", "shoulder_earliest_deg", sh_lo, "deg");
    file_.attr("/summary", "shoulder_latest_deg", sh_hi, "deg");
    file_.attr("/summary", "rpm", scene_.rpm, "rev/min");
    file_.attr("/summary", "fraction_critical", scene_.rpm / scene_.critical_rpm);
    file_.attr("/summary", "omega_rad_s", scene_.omega, "rad/s");

    // ---- energy maps per facet and per cell ---------------------------------------------
    const int nf = liner.n_facets();
    if (!L.facet_impact.empty() && nf > 0) {
        std::vector<Real> fi = L.facet_impact, fa = L.facet_abrasion;
        sum_all(comm, fi);
        sum_all(comm, fa);
        const auto nfh = static_cast<hsize_t>(nf);
        std::vector<std::int64_t> lifter(static_cast<std::size_t>(nf)), cell(2 * lifter.size());
        std::vector<Real> area(static_cast<std::size_t>(nf));
        for (int f = 0; f < nf; ++f) {
            const auto& info = liner.facet(f);
            lifter[static_cast<std::size_t>(f)] = info.lifter;
            cell[2 * static_cast<std::size_t>(f)] = info.i;
            cell[2 * static_cast<std::size_t>(f) + 1] = info.j;
            area[static_cast<std::size_t>(f)] = info.area;
        }
        file_.write("/facets/impact_energy", fi, {nfh}, "J");
        file_.write("/facets/abrasion_energy", fa, {nfh}, "J");
        file_.write("/facets/lifter", std::span<const std::int64_t>(lifter), {nfh});
        file_.write("/facets/cell", std::span<const std::int64_t>(cell), {nfh, 2});
        file_.write("/facets/area", area, {nfh}, "m^2");

        const liner::LifterGrid& g = liner.grid();
        const int n = g.n(), m = g.m();
        if (nl > 0 && n > 0 && m > 0) {
            const std::size_t nm = static_cast<std::size_t>(n) * static_cast<std::size_t>(m);
            std::vector<Real> ci(static_cast<std::size_t>(nl) * nm, 0.0), ca(ci.size(), 0.0);
            std::vector<Real> carea(nm, 0.0);
            Real flank_i = 0, flank_a = 0;
            for (int f = 0; f < nf; ++f) {
                const auto& info = liner.facet(f);
                if (info.lifter < 0) continue;
                if (info.i < 0 || info.i >= n) {
                    flank_i += fi[static_cast<std::size_t>(f)];
                    flank_a += fa[static_cast<std::size_t>(f)];
                    continue;
                }
                const std::size_t at = static_cast<std::size_t>(info.i) * static_cast<std::size_t>(m) +
                                       static_cast<std::size_t>(info.j);
                ci[static_cast<std::size_t>(info.lifter) * nm + at] += fi[static_cast<std::size_t>(f)];
                ca[static_cast<std::size_t>(info.lifter) * nm + at] += fa[static_cast<std::size_t>(f)];
                if (info.lifter == 0) carea[at] += info.area;
            }
            std::vector<Real> mi(nm, 0.0), ma(nm, 0.0), mi2(nm), ma2(nm);
            for (int k = 0; k < nl; ++k)
                for (std::size_t q = 0; q < nm; ++q) {
                    mi[q] += ci[static_cast<std::size_t>(k) * nm + q] / nl;
                    ma[q] += ca[static_cast<std::size_t>(k) * nm + q] / nl;
                }
            for (std::size_t q = 0; q < nm; ++q) {
                mi2[q] = carea[q] > 0 ? mi[q] / carea[q] : 0.0;
                ma2[q] = carea[q] > 0 ? ma[q] / carea[q] : 0.0;
            }
            const auto nh = static_cast<hsize_t>(n), mh = static_cast<hsize_t>(m);
            file_.write("/cells/s_nodes", g.s_nodes, {nh + 1}, "m");
            file_.write("/cells/z_nodes", g.z_nodes, {mh + 1}, "m");
            file_.write("/cells/height", g.h, {nh + 1, mh + 1}, "m");
            file_.write("/cells/impact_energy", mi, {nh, mh}, "J");
            file_.write("/cells/abrasion_energy", ma, {nh, mh}, "J");
            file_.write("/cells/impact_energy_per_area", mi2, {nh, mh}, "J/m^2");
            file_.write("/cells/abrasion_energy_per_area", ma2, {nh, mh}, "J/m^2");
            file_.write("/cells/area", carea, {nh, mh}, "m^2");
            file_.write("/cells/impact_energy_by_lifter", ci, {static_cast<hsize_t>(nl), nh, mh}, "J");
            file_.write("/cells/abrasion_energy_by_lifter", ca, {static_cast<hsize_t>(nl), nh, mh},
                        "J");
            file_.attr("/cells", "flank_impact_energy_J", flank_i / nl, "J");
            file_.attr("/cells", "flank_abrasion_energy_J", flank_a / nl, "J");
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
            file_.write("/mesh/triangles", std::span<const std::int64_t>(tris), {tris.size() / 3, 3});
            xdmf_.n_vertices = static_cast<std::int64_t>(verts.size() / 3);
            xdmf_.n_triangles = static_cast<std::int64_t>(tris.size() / 3);
            xdmf_.impact_energy = xdmf_.abrasion_energy = true;
        }
    }

    // ---- collision-event spectra -------------------------------------------------------
    if (eng.config().book.spectra) {
        const Bookkeeping& b = eng.config().book;
        const auto bins = static_cast<std::size_t>(b.spectra_bins);
        std::vector<Real> edges(bins + 1);
        const Real l0 = std::log(b.spectra_e_min), l1 = std::log(b.spectra_e_max);
        for (std::size_t k = 0; k <= bins; ++k)
            edges[k] = std::exp(l0 + (l1 - l0) * static_cast<Real>(k) / static_cast<Real>(bins));
        file_.write("/spectra/edges", edges, {bins + 1}, "J");
        for (auto [name, sp] : {std::pair{"ball_ball", &L.spectrum_ball_ball},
                                std::pair{"ball_wall", &L.spectrum_ball_wall}}) {
            std::vector<std::int64_t> counts = sp->counts;
            counts.push_back(sp->underflow);
            counts.push_back(sp->overflow);
            sum_all(comm, counts);
            std::vector<Real> energy = sp->energy;
            sum_all(comm, energy);
            const std::int64_t under = counts[bins], over = counts[bins + 1];
            counts.resize(bins);
            const std::string p = std::string("/spectra/") + name;
            file_.write(p, std::span<const std::int64_t>(counts), {bins}, "collisions");
            file_.write(p + "_energy", energy, {bins}, "J");
            std::int64_t total = under + over;
            for (auto c : counts) total += c;
            file_.attr(p, "underflow", under);
            file_.attr(p, "overflow", over);
            file_.attr(p, "events", total);
        }
    }

    // ---- position density and charge centre --------------------------------------------
    if (!pdp_counts_.empty()) {
        std::vector<Real> counts = pdp_counts_;
        sum_all(comm, counts);
        const Real total = std::accumulate(counts.begin(), counts.end(), 0.0);
        std::vector<Real> dens(counts.size());
        for (std::size_t k = 0; k < counts.size(); ++k) dens[k] = total > 0 ? counts[k] / total : 0;
        std::vector<Real> xe(static_cast<std::size_t>(pdp_nx_) + 1), ye(static_cast<std::size_t>(pdp_ny_) + 1);
        for (std::size_t k = 0; k < xe.size(); ++k) xe[k] = -pdp_half_ + 2 * pdp_half_ * static_cast<Real>(k) / pdp_nx_;
        for (std::size_t k = 0; k < ye.size(); ++k) ye[k] = -pdp_half_ + 2 * pdp_half_ * static_cast<Real>(k) / pdp_ny_;
        const auto nx = static_cast<hsize_t>(pdp_nx_), ny = static_cast<hsize_t>(pdp_ny_);
        file_.write("/pdp/counts", counts, {nx, ny}, "samples");
        file_.write("/pdp/density", dens, {nx, ny}, "fraction");
        file_.write("/pdp/x_edges", xe, {nx + 1}, "m");
        file_.write("/pdp/y_edges", ye, {ny + 1}, "m");
        std::vector<Real> com{com_x_, com_y_, com_w_};
        sum_all(comm, com);
        if (com[2] > 0) {
            const Real cx = com[0] / com[2], cy = com[1] / com[2];
            Real ang = std::atan2(-cx, cy) * 180.0 / pi;
            if (ang < 0) ang += 360.0;
            file_.attr("/charge", "centre_of_mass_x_m", cx, "m");
            file_.attr("/charge", "centre_of_mass_y_m", cy, "m");
            file_.attr("/charge", "centre_of_mass_angle_deg", ang, "deg");
            file_.attr("/charge", "centre_of_mass_radius_m", std::hypot(cx, cy), "m");
        }
    }

    // ---- ball wear per size class (App. L) -----------------------------------------------
    if (eng.config().book.ball_energies && !scene_.class_diameters.empty()) {
        const ParticleStore& p = eng.particles();
        const std::size_t nc = scene_.class_diameters.size();
        std::vector<Real> acc(3 * nc, 0.0);
        for (std::size_t i = 0; i < p.n_owned; ++i) {
            std::size_t best = 0;
            for (std::size_t k = 1; k < nc; ++k)
                if (std::abs(scene_.class_diameters[k] - 2 * p.radius[i]) <
                    std::abs(scene_.class_diameters[best] - 2 * p.radius[i]))
                    best = k;
            acc[3 * best] += 1;
            acc[3 * best + 1] += p.e_impact[i];
            acc[3 * best + 2] += p.e_abrasion[i];
        }
        sum_all(comm, acc);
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
    }
}

} // namespace mw::sim
