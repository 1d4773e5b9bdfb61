// Real operating time and lifter life of the wear cycle (docs/wear.md §6).
#include "millwear/sim/wear_life.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/mill.hpp"
#include "millwear/output/h5file.hpp"
#include "millwear/wear/volumes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace mw::sim {

namespace {
constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();
constexpr int max_solves = 4;      // solves of an adaptive step
constexpr Real depth_slack = 1.02; // an adaptive step may exceed its depth by 2 %
} // namespace

bool has_real_time(const io::WearSpec& w) noexcept {
    return w.scaling == io::WearScaling::law || w.scaling == io::WearScaling::real_time;
}

Real max_depth_rate(const liner::LifterGrid& g, std::span<const Real> ei, std::span<const Real> ea,
                    Real a_i, Real a_a, Real W, Real window_s) {
    const int n = g.n(), m = g.m();
    Real best = 0;
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            const auto q = static_cast<std::size_t>(i * m + j);
            const Real ds = 0.5 * ((g.s[g.index(i + 1, j)] - g.s[g.index(i, j)]) +
                                   (g.s[g.index(i + 1, j + 1)] - g.s[g.index(i, j + 1)]));
            const Real dz =
                g.z_nodes[static_cast<std::size_t>(j + 1)] - g.z_nodes[static_cast<std::size_t>(j)];
            if (!(ds > 0 && dz > 0)) continue;
            const Real e = a_i * ei[q] + a_a * ea[q];
            best = std::max(best, W * e / window_s * 3600.0 / (ds * dz));
        }
    return best;
}

StepTime plan_step(const io::WearSpec& w, const liner::LifterGrid& g, std::span<const Real> ei,
                   std::span<const Real> ea, Real window_s) {
    StepTime t;
    if (!(window_s > 0))
        throw RunFailure(fmt::format("a wear step in real time needs the window's length (got "
                                     "{:.4g} s)",
                                     window_s));
    if (w.scaling == io::WearScaling::real_time) {
        t.hours = w.real_time / 3600.0;
        t.rate = wear::time_scaled_rate(w.rate_real, w.real_time, window_s);
        return t;
    }
    const Real W = w.law->W;
    if (w.time == io::WearTime::fixed) {
        t.hours = w.hours_per_step;
    } else {
        const Real rate = max_depth_rate(g, ei, ea, w.a_impact, w.a_abrasion, W, window_s);
        if (!(rate > 0))
            throw RunFailure("an adaptive wear step needs energy on a wear cell (none booked)");
        t.hours = w.max_depth_per_step / rate;
    }
    t.rate = W * t.hours * 3600.0 / window_s;
    return t;
}

Real max_node_drop(std::span<const Real> before, std::span<const Real> after) {
    Real d = 0;
    for (std::size_t k = 0; k < std::min(before.size(), after.size()); ++k)
        d = std::max(d, before[k] - after[k]);
    return d;
}

WearOutcome solve_timed(const io::WearSpec& w, std::span<const Real> before, StepTime& t,
                        const std::function<WearOutcome(Real)>& solve) {
    WearOutcome o = solve(t.rate);
    if (w.scaling != io::WearScaling::law || w.time != io::WearTime::adaptive) return o;
    Real last = -1;
    for (int k = 1; k < max_solves; ++k) {
        const Real drop = max_node_drop(before, o.heights);
        const Real d = w.max_depth_per_step;
        // too deep, or less than half as deep as asked (the hottest cell's nodes are held by a
        // bound, e.g. on the shell): scale the hours, at most 4 times up per solve
        const bool deep = drop > depth_slack * d, shallow = drop > 0 && drop < 0.5 * d;
        if (!(deep || shallow) || drop == last) break;
        const Real f = std::min(d / drop, 4.0);
        t.hours *= f;
        t.rate *= f;
        last = drop;
        o = solve(t.rate);
    }
    return o;
}

ProfileState profile_state(const liner::LifterGrid& g, std::span<const Real> h, Real y_min,
                           Real lost) {
    ProfileState p;
    p.volume_lost_fraction = lost;
    p.max_height = std::numeric_limits<Real>::infinity();
    p.min_thickness = std::numeric_limits<Real>::infinity();
    for (int j = 0; j <= g.m(); ++j) {
        Real top = -std::numeric_limits<Real>::infinity();
        for (int i = 0; i <= g.n(); ++i) {
            const Real y = h[g.index(i, j)];
            top = std::max(top, y);
            p.min_thickness = std::min(p.min_thickness, y - y_min);
        }
        p.max_height = std::min(p.max_height, top);
    }
    return p;
}

Real start_volume(const liner::LifterGrid& g, std::span<const Real> h0) {
    return wear::grid_volume(g.s_nodes, g.z_nodes, h0);
}

void book_profile_state(const liner::LifterGrid& g, const io::WearSpec& w,
                        std::span<const WearStepRecord> done, Real start_hours, WearStepRecord& r,
                        const WearOutcome& o) {
    const Real before = done.empty() ? start_hours : done.back().service_hours;
    r.service_hours = has_real_time(w) ? before + r.hours : nan;
    if (!has_real_time(w)) r.hours = nan;
    const Real v0 = start_volume(g, done.empty() ? r.height : done.front().height);
    Real removed = 0;
    for (Real v : o.removed) removed += v;
    const Real lost0 = done.empty() ? 0.0 : done.back().volume_lost_fraction;
    r.volume_lost_fraction = v0 > 0 ? lost0 + removed / v0 : nan;
    const ProfileState a = profile_state(g, r.height, w.y_min, lost0);
    const ProfileState b = profile_state(g, o.heights, w.y_min, r.volume_lost_fraction);
    r.max_height_before = a.max_height;
    r.max_height_after = b.max_height;
    r.min_thickness_before = a.min_thickness;
    r.min_thickness_after = b.min_thickness;
    r.max_depth = max_node_drop(r.height, o.heights);
}

namespace {

struct Candidate {
    Real hours = nan;
    std::string criterion, when;
    std::int64_t step = 0;
};

/// Linear interpolation of the hours where q crosses `limit` between (t0, q0) and (t1, q1);
/// `down`: q falls to the limit (heights), else rises to it (losses).
std::optional<Real> crossing(Real t0, Real q0, Real t1, Real q1, Real limit, bool down) {
    const bool met = down ? q1 <= limit : q1 >= limit;
    if (!met) return std::nullopt;
    const bool before = down ? q0 <= limit : q0 >= limit;
    if (before) return t0;
    const Real f = (limit - q0) / (q1 - q0);
    return t0 + std::clamp(f, 0.0, 1.0) * (t1 - t0);
}

std::string mm(Real m) {
    return fmt::format("{:.4g} mm", 1000 * m);
}

/// Signed difference a - b of two angles in degrees, in (-180, 180].
Real angle_diff(Real a, Real b) {
    Real d = std::fmod(a - b, 360.0);
    if (d > 180) d -= 360;
    if (d <= -180) d += 360;
    return d;
}

} // namespace

LifeResult find_life(const io::LifeSpec& l, std::span<const WearStepRecord> st, Real start) {
    Candidate best;
    auto offer = [&](std::optional<Real> t, std::string what, std::string when, std::int64_t step) {
        if (t && (std::isnan(best.hours) || *t < best.hours))
            best = Candidate{*t, std::move(what), std::move(when), step};
    };
    for (std::size_t k = 0; k < st.size(); ++k) {
        const WearStepRecord& r = st[k];
        if (std::isnan(r.service_hours) || std::isnan(r.hours)) break;
        const Real t1 = r.service_hours, t0 = t1 - r.hours;
        const Real lost0 = k == 0 ? 0.0 : st[k - 1].volume_lost_fraction;
        const auto step = static_cast<std::int64_t>(k + 1);
        const std::string during = fmt::format("during step {}", step);
        if (!std::isnan(l.max_height))
            offer(crossing(t0, r.max_height_before, t1, r.max_height_after, l.max_height, true),
                  "max height limit " + mm(l.max_height), during, step);
        if (!std::isnan(l.min_thickness))
            offer(crossing(t0, r.min_thickness_before, t1, r.min_thickness_after, l.min_thickness,
                           true),
                  "minimum thickness " + mm(l.min_thickness) + " above the backing", during, step);
        if (!std::isnan(l.area_fraction))
            offer(crossing(t0, lost0, t1, r.volume_lost_fraction, l.area_fraction, false),
                  fmt::format("area loss {:.4g} %", 100 * l.area_fraction), during, step);
        if (!std::isnan(l.volume_fraction))
            offer(crossing(t0, lost0, t1, r.volume_lost_fraction, l.volume_fraction, false),
                  fmt::format("volume loss {:.4g} %", 100 * l.volume_fraction), during, step);
        // a window measures the profile at the start of its step: the drop between the windows
        // of steps k + 1 and k + 2 happened during step k + 1
        if (k + 1 < st.size()) {
            const WearStepRecord& nx = st[k + 1];
            const std::string between =
                fmt::format("between the windows of steps {} and {}", step, step + 1);
            const Real p0 = st[0].power;
            if (!std::isnan(l.power_drop) && p0 > 0)
                offer(crossing(t0, (p0 - r.power) / p0, t1, (p0 - nx.power) / p0, l.power_drop,
                               false),
                      fmt::format("power drop {:.4g} %", 100 * l.power_drop), between, step);
            const Real s0 = st[0].shoulder;
            if (!std::isnan(l.shoulder_drop) && std::isfinite(s0) && std::isfinite(r.shoulder) &&
                std::isfinite(nx.shoulder))
                offer(crossing(t0, angle_diff(s0, r.shoulder), t1, angle_diff(s0, nx.shoulder),
                               l.shoulder_drop, false),
                      fmt::format("shoulder drop {:.4g} deg", l.shoulder_drop), between, step);
        }
        if (best.step > 0 && best.step < step) break; // an earlier step has it
    }
    (void)start;
    LifeResult res;
    res.hours = best.hours;
    res.criterion = best.criterion;
    res.when = best.when;
    res.step = best.step;
    return res;
}

std::string thousands(Real h) {
    if (!std::isfinite(h)) return "NaN";
    if (std::abs(h) < 100) return fmt::format("{:.3g}", h); // laboratory tests: minutes matter
    const auto v = static_cast<long long>(std::llround(h));
    std::string d = std::to_string(v < 0 ? -v : v), out;
    for (std::size_t k = 0; k < d.size(); ++k) {
        if (k > 0 && (d.size() - k) % 3 == 0) out += ',';
        out += d[k];
    }
    return (v < 0 ? "-" : "") + out;
}

std::string life_line(const io::WearSpec& w, const LifeResult& life,
                      std::span<const WearStepRecord> st) {
    if (life.met())
        return fmt::format("lifter life: {} h ({} reached {})", thousands(life.hours),
                           life.criterion, life.when);
    const Real h = st.empty() ? nan : st.back().service_hours;
    const std::string state =
        st.empty()
            ? std::string()
            : fmt::format("; at {} h: {:.4g} % of the volume lost, max height {}", thousands(h),
                          100 * st.back().volume_lost_fraction, mm(st.back().max_height_after));
    return fmt::format(
        "lifter life: not reached in {} wear step(s) ({}){}", st.size(),
        w.life.any() ? "no criterion of [wear.life] met" : "no [wear.life] criterion given", state);
}

std::string wear_mode_text(const io::WearSpec& w) {
    switch (w.scaling) {
    case io::WearScaling::law:
        return w.law && !w.law->file.empty()
                   ? fmt::format("law ({}, W = {:.6g} m^3/J)", w.law->file.string(), w.law->W)
                   : fmt::format("law (inline, W = {:.6g} m^3/J)", w.law ? w.law->W : 0.0);
    case io::WearScaling::real_time:
        return fmt::format("real time (wear.rate_real = {:.6g} m^3/J, {:.6g} h per step)",
                           w.rate_real, w.real_time / 3600);
    case io::WearScaling::target_area_fraction:
        return fmt::format("calibrated on this run (wear.target_area_fraction = {:.6g}); no real "
                           "time, predicts nothing",
                           w.target_fraction);
    case io::WearScaling::target_volume_fraction:
        return fmt::format("calibrated on this run (wear.target_volume_fraction = {:.6g}); no "
                           "real time, predicts nothing",
                           w.target_fraction);
    case io::WearScaling::rate:
        break;
    }
    return fmt::format("rate per window joule (wear.rate = {:.6g} m^3/J); no real time", w.rate);
}

void write_life_attrs(output::H5File& f, const io::WearSpec& spec,
                      std::span<const WearStepRecord> steps, Real start_hours) {
    f.attr("/wear", "mode", wear_mode_text(spec));
    f.attr("/wear", "start_service_hours", start_hours, "h");
    if (spec.law) {
        f.attr("/wear", "law_W_m3_per_J", spec.law->W, "m^3/J");
        f.attr("/wear", "law_material", spec.law->material);
        f.attr("/wear", "law_file", spec.law->file.string());
    }
    if (has_real_time(spec))
        f.attr(
            "/wear", "time_steps",
            std::string(
                spec.scaling == io::WearScaling::law && spec.time == io::WearTime::adaptive
                    ? fmt::format("adaptive, wear.max_depth_per_step = {:.6g} m",
                                  spec.max_depth_per_step)
                    : fmt::format("fixed, {:.6g} h per step", spec.scaling == io::WearScaling::law
                                                                  ? spec.hours_per_step
                                                                  : spec.real_time / 3600)));
    const LifeResult life = find_life(spec.life, steps, start_hours);
    f.attr("/wear", "life_hours", life.hours, "h");
    f.attr("/wear", "life_criterion",
           life.met() ? fmt::format("{} reached {}", life.criterion, life.when) : std::string());
    f.attr("/wear", "life_line", life_line(spec, life, steps));
}

Real charge_angle_deg(Real x, Real y, Real wsum) {
    if (!(wsum > 0)) return nan;
    return liner::mill_angle(x / wsum, y / wsum) * 180.0 / pi;
}

} // namespace mw::sim
