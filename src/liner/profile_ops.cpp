#include "millwear/liner/profile_ops.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <utility>

namespace mw::liner {

namespace {

[[noreturn]] void fail(const OpSite& site, const std::string& suffix, const std::string& why) {
    throw InputError(site.file, site.key + suffix, why, site.line);
}

Profile column(const HeightTable& t, std::size_t j) {
    const std::size_t nz = t.z.size();
    Profile p{t.s, std::vector<Real>(t.s.size()), t.source};
    for (std::size_t i = 0; i < t.s.size(); ++i) p.h[i] = t.h[i * nz + j];
    return p;
}

void check_table_shape(const HeightTable& t, const OpSite& site) {
    if (t.s.size() < 2 || t.z.empty() || t.h.size() != t.s.size() * t.z.size())
        fail(site, "",
             fmt::format("the height table {} needs >= 2 s rows and full rows", t.source));
}

/// Integral over [0, ds] of f(h) = h (1 - h / 2R) for h linear from a to b, both >= 0.
Real strip(Real ds, Real a, Real b, Real R) {
    return ds * (0.5 * (a + b) - (a * a + a * b + b * b) / (6.0 * R));
}

} // namespace

Real shim_tilt(Real base, Real bar, Real R, const OpSite& site) {
    if (!(R > 0) || !std::isfinite(R)) fail(site, "", fmt::format("shell radius {} m", R));
    if (!(base > 0) || !std::isfinite(base))
        fail(site, "", fmt::format("the lifter's base width must be > 0, got {} m", base));
    const Real c = 2 * R * std::sin(base / (2 * R)); // chord from the leading to the back foot
    if (!(bar > 0) || !std::isfinite(bar) || !(bar < c))
        fail(site, ".height",
             fmt::format("the bar height must be in (0, {:.6g}) m (the chord from the lifter's "
                         "leading foot to its back foot), got {}",
                         c, bar));
    const Real cos0 = c / (2 * R);
    const Real cos1 = (R * R + c * c - (R - bar) * (R - bar)) / (2 * R * c);
    return std::acos(cos0) - std::acos(std::clamp(cos1, Real(-1), Real(1)));
}

Profile shim_profile(const Profile& p, Real bar, Real R, const OpSite& site) {
    if (p.s.size() < 2 || p.s.size() != p.h.size())
        fail(site, "", "the profile needs at least 2 (s, h) nodes");
    if (p.h.front() < 0 || p.h.back() < 0)
        fail(site, "",
             fmt::format("the shim tilts the lifter about its feet on the shell; the "
                         "end nodes must be on or above it, got h = {} and {} m",
                         p.h.front(), p.h.back()));
    const Real s0 = p.s.front();
    const Real alpha = shim_tilt(p.s.back() - s0, bar, R, site);
    const Real ca = std::cos(alpha), sa = std::sin(alpha);
    // Frame: the axis at the origin, the leading foot F = (0, R), x along the shell backwards.
    auto turn = [&](Real s, Real h) {
        const Real psi = (s - s0) / R;
        const Real dx = (R - h) * std::sin(psi), dy = (R - h) * std::cos(psi) - R;
        const Real x = dx * ca + dy * sa, y = R - dx * sa + dy * ca; // clockwise: back up
        return std::pair<Real, Real>{s0 + R * std::atan2(x, y), R - std::hypot(x, y)};
    };
    std::vector<std::pair<Real, Real>> q;
    std::vector<int> node; // profile node of each point (-1: a foot)
    if (p.h.front() > 0) {
        q.emplace_back(s0, 0.0); // the leading foot (the pivot) stays
        node.push_back(-1);
    }
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        q.push_back(turn(p.s[i], p.h[i]));
        node.push_back(static_cast<int>(i));
    }
    if (p.h.back() > 0) {
        q.push_back(turn(p.s.back(), 0.0)); // the back foot, now on the bar
        node.push_back(-1);
    }
    // The most forward point starts the profile; the points before it lie under the
    // overhang of the tilted leading face.
    std::size_t k = 0;
    for (std::size_t a = 1; a < q.size(); ++a)
        if (q[a].first < q[k].first) k = a;
    Profile out{{}, {}, p.source};
    for (std::size_t a = k; a < q.size(); ++a) {
        if (!out.s.empty() && !(q[a].first > out.s.back())) {
            const int i = node[a - 1], j = node[a];
            fail(site, "",
                 fmt::format("a bar of {} m tilts the lifter by {:.4g} deg, which turns the face "
                             "between profile nodes {} and {} past the radial: an (s, h) profile "
                             "cannot overhang (a smaller bar or a less steep face is needed)",
                             bar, alpha * 180 / pi, i, j));
        }
        out.s.push_back(q[a].first);
        out.h.push_back(q[a].second);
    }
    for (std::size_t a = 0; a < k; ++a) {
        const Real under = interpolate(out.s, out.h, q[a].first);
        if (q[a].second > under + 1e-12 * R)
            fail(site, "",
                 fmt::format("a bar of {} m tilts the lifter's front into an overhang with "
                             "profile node {} above the profile that hides it",
                             bar, node[a]));
    }
    return out;
}

Profile raise_profile(const Profile& p, Real dh) {
    Profile out = p;
    for (Real& h : out.h) h += dh;
    return out;
}

Profile reverse_profile(const Profile& p) {
    Profile out{{}, {}, p.source};
    const std::size_t n = p.s.size();
    const Real s0 = p.s.front(), s1 = p.s.back();
    for (std::size_t i = 0; i < n; ++i) {
        out.s.push_back(s0 + (s1 - p.s[n - 1 - i]));
        out.h.push_back(p.h[n - 1 - i]);
    }
    return out;
}

HeightTable shim_table(const HeightTable& t, Real bar, Real R, const OpSite& site) {
    check_table_shape(t, site);
    const std::size_t nz = t.z.size(), ns = t.s.size();
    bool same = true;
    for (std::size_t i = 0; i < ns && same; ++i)
        for (std::size_t j = 1; j < nz; ++j)
            if (t.h[i * nz + j] != t.h[i * nz]) same = false;
    Profile mean{t.s, std::vector<Real>(ns, 0.0), t.source};
    if (same) {
        mean = column(t, 0);
    } else {
        for (std::size_t i = 0; i < ns; ++i)
            for (std::size_t j = 0; j < nz; ++j) mean.h[i] += t.h[i * nz + j] / Real(nz);
    }
    const Profile ms = shim_profile(mean, bar, R, site);
    HeightTable out{ms.s, t.z, std::vector<Real>(ms.s.size() * nz), t.source};
    for (std::size_t j = 0; j < nz; ++j) {
        const Profile c = same ? ms : shim_profile(column(t, j), bar, R, site);
        for (std::size_t i = 0; i < ms.s.size(); ++i)
            out.h[i * nz + j] = same ? c.h[i] : interpolate(c.s, c.h, ms.s[i]);
    }
    return out;
}

HeightTable raise_table(const HeightTable& t, Real dh) {
    HeightTable out = t;
    for (Real& h : out.h) h += dh;
    return out;
}

HeightTable reverse_table(const HeightTable& t) {
    HeightTable out = t;
    const std::size_t nz = t.z.size(), ns = t.s.size();
    const Real s0 = t.s.front(), s1 = t.s.back();
    for (std::size_t i = 0; i < ns; ++i) {
        out.s[i] = s0 + (s1 - t.s[ns - 1 - i]);
        for (std::size_t j = 0; j < nz; ++j) out.h[i * nz + j] = t.h[(ns - 1 - i) * nz + j];
    }
    return out;
}

void check_lifter_fits(const Profile& p, const LifterFit& fit, const OpSite& site) {
    const std::string where = p.source.empty() ? std::string() : " (from " + p.source + ")";
    if (p.s.size() < 2 || p.s.size() != p.h.size())
        fail(site, "", "the lifter profile needs at least 2 (s, h) nodes" + where);
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        if (!std::isfinite(p.s[i]) || !std::isfinite(p.h[i]))
            fail(site, "", fmt::format("node {} of the lifter profile is not finite{}", i, where));
        if (i > 0 && !(p.s[i] > p.s[i - 1]))
            fail(site, "",
                 fmt::format("the lifter profile's s must increase strictly: node {} has s = {} "
                             "m after {} m{}",
                             i, p.s[i], p.s[i - 1], where));
    }
    const Real pitch = 2 * pi * fit.radius / std::max(1, fit.n_lifters);
    const Real width = p.s.back() - p.s.front();
    if (!(width < pitch))
        fail(site, "",
             fmt::format("the lifter is {:.6g} m wide along the shell, not narrower than the "
                         "pitch 2 pi R / N = {:.6g} m of its {} lifters: it would touch its "
                         "neighbours{}",
                         width, pitch, fit.n_lifters, where));
    for (const auto& [h, which] :
         {std::pair{p.h.front(), "first (leading)"}, std::pair{p.h.back(), "last (trailing)"}})
        if (h < 0)
            fail(site, "",
                 fmt::format("the {} node of the lifter profile is {:.6g} m below the shell; the "
                             "end nodes carry the flanks and must have h >= 0{}",
                             which, -h, where));
    const Real top = *std::max_element(p.h.begin(), p.h.end());
    const Real limit = fit.radius - fit.clearance;
    if (!(top < limit))
        fail(site, "",
             fmt::format("the lifter is {:.6g} m high; it must be lower than R - d_max = {:.6g} "
                         "m so that the largest balls ({:.6g} m) pass its top{}",
                         top, limit, fit.clearance, where));
}

void check_lifter_fits(const HeightTable& t, const LifterFit& fit, const OpSite& site) {
    check_table_shape(t, site);
    for (std::size_t j = 0; j < t.z.size(); ++j) check_lifter_fits(column(t, j), fit, site);
}

Real cross_section_area(std::span<const Real> s, std::span<const Real> h, Real R) {
    Real a = 0;
    for (std::size_t i = 0; i + 1 < s.size() && i + 1 < h.size(); ++i) {
        const Real ds = s[i + 1] - s[i], h0 = h[i], h1 = h[i + 1];
        if (h0 >= 0 && h1 >= 0) {
            a += strip(ds, h0, h1, R);
        } else if (h0 > 0 || h1 > 0) { // crosses the shell: the part above it
            const Real up = std::max(h0, h1);
            a += strip(ds * up / (up - std::min(h0, h1)), 0.0, up, R);
        }
    }
    return a;
}

Real cross_section_area(const Profile& p, Real R) {
    return cross_section_area(p.s, p.h, R);
}

Real lifter_volume(const LifterGrid& g, Real R) {
    const int n = g.n(), m = g.m();
    std::vector<Real> s(static_cast<std::size_t>(n + 1)), h(s.size()), area;
    for (int j = 0; j <= m; ++j) {
        for (int i = 0; i <= n; ++i) {
            s[static_cast<std::size_t>(i)] = g.s[g.index(i, j)];
            h[static_cast<std::size_t>(i)] = g.h[g.index(i, j)];
        }
        area.push_back(cross_section_area(s, h, R));
    }
    Real v = 0;
    for (int j = 0; j < m; ++j)
        v += 0.5 * (area[static_cast<std::size_t>(j)] + area[static_cast<std::size_t>(j) + 1]) *
             (g.z_nodes[static_cast<std::size_t>(j) + 1] - g.z_nodes[static_cast<std::size_t>(j)]);
    return v;
}

} // namespace mw::liner
