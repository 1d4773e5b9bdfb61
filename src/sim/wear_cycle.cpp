#include "millwear/sim/wear_cycle.hpp"

#include "millwear/liner/mill.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/output/xdmf.hpp"

#include <fmt/format.h>

#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>

namespace mw::sim {

std::vector<int> WearStepRecord::take(const WearOutcome& o, Real y_min) {
    removed = o.removed;
    iterations = o.iterations;
    s2 = o.s2;
    max_coplanarity_residual = o.max_coplanarity_residual;
    converged = o.converged;
    converged_reason = o.converged_reason;
    multiplier_rounds = o.multiplier_rounds;
    fixed_nodes = o.fixed_nodes;
    for (const auto& [term, value] : o.terms)
        for (std::size_t t = 0; t < kS2Terms.size(); ++t)
            if (term == kS2Terms[t]) terms[t] = value;
    std::vector<int> reached;
    for (int q : o.nodes_at_y_min)
        if (height[static_cast<std::size_t>(q)] > y_min + 1e-9) reached.push_back(q);
    nodes_at_y_min = static_cast<std::int64_t>(reached.size());
    return reached;
}

std::vector<Real> WearStepRecord::pack() const {
    std::vector<Real> v;
    for (const auto* a :
         {&height, &s, &impact, &abrasion, &flank_impact, &flank_abrasion, &predicted, &removed}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    v.insert(v.end(),
             {power, torque, toe, shoulder, rate, static_cast<Real>(iterations), s2,
              max_coplanarity_residual, static_cast<Real>(nodes_at_y_min), converged ? 1.0 : 0.0,
              static_cast<Real>(multiplier_rounds), static_cast<Real>(fixed_nodes)});
    v.insert(v.end(), terms.begin(), terms.end());
    // the reason, one character per value (bytes are exact in a double)
    v.push_back(static_cast<Real>(converged_reason.size()));
    for (const char ch : converged_reason) v.push_back(static_cast<unsigned char>(ch));
    v.insert(v.end(), {hours, service_hours, charge_angle, volume_lost_fraction, max_height_before,
                       max_height_after, min_thickness_before, min_thickness_after, max_depth,
                       static_cast<Real>(solves)});
    v.insert(v.end(), age.value.begin(), age.value.end());
    v.insert(v.end(), age.sd.begin(), age.sd.end());
    v.push_back(static_cast<Real>(age.blocks));
    for (const auto* a : {&age.per_block, &age.spectra}) {
        v.push_back(static_cast<Real>(a->size()));
        v.insert(v.end(), a->begin(), a->end());
    }
    return v;
}

WearStepRecord WearStepRecord::unpack(std::span<const Real> v, std::size_t& at, bool timed,
                                      bool aged) {
    WearStepRecord r;
    auto take = [&](std::vector<Real>& a) {
        if (at >= v.size()) throw std::out_of_range("wear step record");
        const auto n = static_cast<std::size_t>(v[at++]);
        if (at + n > v.size()) throw std::out_of_range("wear step record");
        a.assign(v.begin() + static_cast<std::ptrdiff_t>(at),
                 v.begin() + static_cast<std::ptrdiff_t>(at + n));
        at += n;
    };
    for (auto* a : {&r.height, &r.s, &r.impact, &r.abrasion, &r.flank_impact, &r.flank_abrasion,
                    &r.predicted, &r.removed})
        take(*a);
    if (at + 12 + r.terms.size() + 1 > v.size()) throw std::out_of_range("wear step record");
    r.power = v[at++];
    r.torque = v[at++];
    r.toe = v[at++];
    r.shoulder = v[at++];
    r.rate = v[at++];
    r.iterations = static_cast<int>(v[at++]);
    r.s2 = v[at++];
    r.max_coplanarity_residual = v[at++];
    r.nodes_at_y_min = static_cast<std::int64_t>(v[at++]);
    r.converged = v[at++] != 0;
    r.multiplier_rounds = static_cast<int>(v[at++]);
    r.fixed_nodes = static_cast<int>(v[at++]);
    for (Real& t : r.terms) t = v[at++];
    const auto len = static_cast<std::size_t>(v[at++]);
    if (at + len > v.size()) throw std::out_of_range("wear step record");
    for (std::size_t k = 0; k < len; ++k)
        r.converged_reason.push_back(static_cast<char>(static_cast<unsigned char>(v[at++])));
    if (!timed) return r;
    if (at + 10 > v.size()) throw std::out_of_range("wear step record");
    for (Real* x : {&r.hours, &r.service_hours, &r.charge_angle, &r.volume_lost_fraction,
                    &r.max_height_before, &r.max_height_after, &r.min_thickness_before,
                    &r.min_thickness_after, &r.max_depth})
        *x = v[at++];
    r.solves = static_cast<int>(v[at++]);
    if (!aged) return r;
    if (at + 2 * kAgeScalars.size() + 1 > v.size()) throw std::out_of_range("wear step record");
    for (Real& x : r.age.value) x = v[at++];
    for (Real& x : r.age.sd) x = v[at++];
    r.age.blocks = static_cast<std::int64_t>(v[at++]);
    for (auto* a : {&r.age.per_block, &r.age.spectra}) take(*a);
    return r;
}

namespace {
/// One frame's profile and window: heights and arc lengths (grid layout), the cell energies
/// [n m] and flank energies [2 m] (empty: no window ran on this profile).
struct FrameSource {
    const std::vector<Real>* h = nullptr;
    const std::vector<Real>* s = nullptr;
    const WearStepRecord* window = nullptr;
    Real age = std::numeric_limits<Real>::quiet_NaN(); ///< h of service
};
} // namespace

void write_step_datasets(output::H5File& f, const std::string& grp, const WearStepRecord& r, int n,
                         int m, StepDatasets what) {
    const auto n0 = static_cast<hsize_t>(n), m0 = static_cast<hsize_t>(m);
    f.write(grp + "/height", r.height, {n0 + 1, m0 + 1}, "m");
    f.write(grp + "/s", r.s, {n0 + 1, m0 + 1}, "m");
    f.write(grp + "/impact_energy", r.impact, {n0, m0}, "J");
    f.write(grp + "/abrasion_energy", r.abrasion, {n0, m0}, "J");
    f.write(grp + "/predicted_volume", r.predicted, {n0, m0}, "m^3");
    if (!what.updated) return;
    f.write(grp + "/removed_volume", r.removed, {n0, m0}, "m^3");
    if (!what.flanks) return;
    f.write(grp + "/flank_impact_energy", r.flank_impact, {2, m0}, "J");
    f.write(grp + "/flank_abrasion_energy", r.flank_abrasion, {2, m0}, "J");
}

void write_update_attrs(output::H5File& f, const std::string& grp, const WearStepRecord& r) {
    f.attr(grp, "hours", r.hours, "h");
    f.attr(grp, "service_hours", r.service_hours, "h");
    f.attr(grp, "rate_m3_per_J", r.rate, "m^3/J");
    f.attr(grp, "volume_lost_fraction", r.volume_lost_fraction);
    f.attr(grp, "max_height_m", r.max_height_after, "m");
    f.attr(grp, "min_thickness_m", r.min_thickness_after, "m");
    f.attr(grp, "max_depth_m", r.max_depth, "m");
    f.attr(grp, "solves", static_cast<std::int64_t>(r.solves));
    f.attr(grp, "iterations", static_cast<std::int64_t>(r.iterations));
    f.attr(grp, "objective_S2", r.s2);
    f.attr(grp, "nodes_at_y_min", r.nodes_at_y_min);
}

std::vector<output::WearFrame> write_wear_meshes(output::H5File& f, const liner::MillLiner& liner,
                                                 std::span<const WearStepRecord> steps,
                                                 const WearStepRecord* failed, Real start_hours) {
    const liner::LifterGrid& g0 = liner.grid();
    std::vector<FrameSource> src;
    for (std::size_t k = 0; k < steps.size(); ++k)
        src.push_back({&steps[k].height, &steps[k].s, &steps[k],
                       k == 0 ? start_hours : steps[k - 1].service_hours});
    const Real last_age = steps.empty() ? start_hours : steps.back().service_hours;
    if (failed != nullptr)
        src.push_back({&failed->height, &failed->s, failed, last_age});
    else
        src.push_back({&g0.h, &g0.s, nullptr, last_age});
    const std::vector<Real>& h_first = *src.front().h;
    const int n = g0.n(), m = g0.m();
    const Real nan = std::numeric_limits<Real>::quiet_NaN();
    std::vector<output::WearFrame> frames;
    for (std::size_t k = 0; k < src.size(); ++k) {
        const FrameSource& fs = src[k];
        if (fs.h->size() != g0.h.size() || fs.s->size() != g0.s.size()) continue;
        liner::LifterGrid g = g0;
        g.h = *fs.h;
        g.s = *fs.s;
        std::optional<liner::MillLiner> one;
        try {
            one.emplace(liner.config(), std::move(g));
        } catch (const std::exception&) {
            continue; // the same on every rank: the frames stay collective
        }
        const geometry::SurfaceMesh& mesh = one->reference_lifter();
        const int nf = mesh.n_triangles();
        std::vector<std::int64_t> tris;
        tris.reserve(3 * static_cast<std::size_t>(nf));
        for (const auto& t : mesh.triangles())
            for (const int q : t) tris.push_back(q);
        // the two flank facets of each axial cell share its flank energy
        std::map<std::pair<int, int>, Real> flank_area;
        for (int t = 0; t < nf; ++t) {
            const auto fi = one->facet(t);
            if (fi.i < 0 || fi.i >= n) flank_area[{fi.i, fi.j}] += fi.area;
        }
        const Real tiny_area = 1e-14 * liner.radius() * liner.radius();
        std::vector<Real> impact(static_cast<std::size_t>(nf)), abrasion(impact.size()),
            loss(impact.size());
        const auto node_count = static_cast<int>(g0.h.size());
        for (int t = 0; t < nf; ++t) {
            const auto fi = one->facet(t);
            const bool flank = fi.i < 0 || fi.i >= n;
            const auto ts = static_cast<std::size_t>(t);
            if (fs.window == nullptr) {
                impact[ts] = abrasion[ts] = nan;
            } else if (!flank) {
                const auto c = static_cast<std::size_t>(fi.i * m + fi.j);
                const Real a = one->cell_area(fi.i, fi.j);
                impact[ts] = a > tiny_area ? fs.window->impact[c] / a : 0;
                abrasion[ts] = a > tiny_area ? fs.window->abrasion[c] / a : 0;
            } else {
                const auto c = static_cast<std::size_t>((fi.i < 0 ? 0 : m) + fi.j);
                const Real a = flank_area[{fi.i, fi.j}];
                const bool has = a > tiny_area && c < fs.window->flank_impact.size();
                impact[ts] = has ? fs.window->flank_impact[c] / a : 0;
                abrasion[ts] = has ? fs.window->flank_abrasion[c] / a : 0;
            }
            // height loss since frame 0: over the facet's grid nodes (vertex q < (n+1)(m+1) is
            // node q of the grid), a flank facet over its end nodes at z nodes j and j + 1
            Real sum = 0;
            int cnt = 0;
            auto add = [&](std::size_t q) {
                sum += h_first[q] - (*fs.h)[q];
                ++cnt;
            };
            if (flank) {
                const int ie = fi.i < 0 ? 0 : n;
                add(g0.index(ie, fi.j));
                add(g0.index(ie, fi.j + 1));
            } else {
                for (const int q : mesh.triangle(t))
                    if (q < node_count) add(static_cast<std::size_t>(q));
            }
            loss[ts] = cnt > 0 ? sum / cnt : 0;
        }
        const std::string grp = fmt::format("/wear/step_{:03}", k);
        const auto nv = static_cast<hsize_t>(mesh.n_vertices());
        const auto F = static_cast<hsize_t>(nf);
        f.write(grp + "/mesh/vertices", mesh.vertices(), {nv, 3}, "m");
        f.write(grp + "/mesh/triangles", std::span<const std::int64_t>(tris), {F, 3});
        f.attr(grp + "/mesh", "service_hours", fs.age, "h");
        f.write(grp + "/facets/impact_energy_per_area", impact, {F}, "J/m^2");
        f.write(grp + "/facets/abrasion_energy_per_area", abrasion, {F}, "J/m^2");
        f.write(grp + "/facets/height_loss", loss, {F}, "m");
        output::WearFrame w;
        w.step = static_cast<std::int64_t>(k);
        w.time = fs.age;
        w.n_vertices = static_cast<std::int64_t>(nv);
        w.n_triangles = nf;
        w.impact_energy_per_area = w.abrasion_energy_per_area = w.height_loss = true;
        frames.push_back(w);
    }
    bool hours = !frames.empty();
    for (const auto& w : frames) hours = hours && std::isfinite(w.time);
    if (!hours)
        for (auto& w : frames) w.time = static_cast<double>(w.step);
    return frames;
}

} // namespace mw::sim
