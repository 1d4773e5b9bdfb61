// The end-of-run summary on screen, read back from the committed result file (results.hpp).
#include "millwear/output/h5file.hpp"
#include "millwear/sim/results.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace mw::sim {
namespace {

constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();

/// The profile's area over s (trapezoid rule on the mean over z of the heights), from a wear
/// step's /height and /s [n+1, m+1].
Real profile_area(const output::H5File& f, const std::string& grp) {
    if (!f.exists(grp + "/height") || !f.exists(grp + "/s")) return nan;
    const auto d = f.dims(grp + "/height");
    const auto h = f.read_double(grp + "/height");
    const auto s = f.read_double(grp + "/s");
    if (d.size() != 2 || s.size() != h.size() || d[0] < 2) return nan;
    const std::size_t n1 = d[0], m1 = d[1];
    Real area = 0;
    for (std::size_t i = 0; i + 1 < n1; ++i) {
        Real hs = 0, ss0 = 0, ss1 = 0, hs1 = 0;
        for (std::size_t j = 0; j < m1; ++j) {
            hs += h[i * m1 + j];
            hs1 += h[(i + 1) * m1 + j];
            ss0 += s[i * m1 + j];
            ss1 += s[(i + 1) * m1 + j];
        }
        area += 0.5 * (hs + hs1) / static_cast<Real>(m1) * (ss1 - ss0) / static_cast<Real>(m1);
    }
    return area;
}

/// Each line of `text` (the /summary `warnings`, one a line) with `prefix` before it.
std::string prefixed_lines(const std::string& text, const std::string& prefix) {
    std::string out;
    std::size_t at = 0;
    while (at < text.size()) {
        const std::size_t nl = std::min(text.find('\n', at), text.size());
        out += prefix + text.substr(at, nl - at) + "\n";
        at = nl + 1;
    }
    return out;
}

} // namespace

std::string result_summary(MPI_Comm comm, const std::filesystem::path& path, bool warnings_only) {
    const output::H5File f = output::H5File::open_read(comm, path);
    const std::string s = "/summary";
    if (warnings_only) // `run -q`: the warnings alone, for stderr
        return prefixed_lines(f.has_attr(s, "warnings") ? f.attr_string(s, "warnings") : "",
                              "[millwear] warning: ");
    auto num = [&](const std::string& obj, const char* name) {
        return f.has_attr(obj, name) ? f.attr_double(obj, name) : nan;
    };
    auto str = [&](const std::string& obj, const char* name) {
        return f.has_attr(obj, name) ? f.attr_string(obj, name) : std::string();
    };
    std::string out = fmt::format("[millwear] result {}\n", path.string());
    const Real P = num(s, "power_W"), Pm = num(s, "power_morrell_W");
    if (std::isfinite(P))
        out += fmt::format("  power            {:.4g} kW ({:.4g} W; drive torque x omega over the "
                           "record)\n",
                           P / 1e3, P);
    if (f.has_attr(s, "power_morrell_W"))
        out += std::isfinite(Pm)
                   ? fmt::format("  Morrell's power  {:.4g} kW ({:.4g} W, {:.3g} x the DEM's; from "
                                 "this run's toe and shoulder)\n",
                                 Pm / 1e3, Pm, std::isfinite(P) && P != 0 ? Pm / P : nan)
                   : std::string("  Morrell's power  not computed: no toe and shoulder\n");
    if (f.has_attr(s, "toe_deg")) {
        const Real toe = num(s, "toe_deg"), sh = num(s, "shoulder_deg");
        const std::string from = str(s, "toe_shoulder_from");
        const Real k = num(s, "toe_shoulder_lifters"), nl = num(s, "n_lifters");
        auto deg = [](Real v) { return std::isfinite(v) ? fmt::format("{:.1f} deg", v) : "none"; };
        std::string how;
        if (from == "pooled")
            how = fmt::format("the pooled curve of {:.0f} lifters", nl);
        else if (std::isfinite(k))
            how =
                fmt::format("mean of {:.0f} of {:.0f} lifters, {:.1f}-{:.1f} and {:.1f}-{:.1f} deg",
                            k, nl, num(s, "toe_earliest_deg"), num(s, "toe_latest_deg"),
                            num(s, "shoulder_earliest_deg"), num(s, "shoulder_latest_deg"));
        out += fmt::format("  toe, shoulder    {}, {} ({}; 0 deg = 12 o'clock, growing with the "
                           "rotation)\n",
                           deg(toe), deg(sh), how);
    }
    const Real eb = num(s, "energy_balance_error");
    if (std::isfinite(eb))
        out += fmt::format("  energy balance   {:+.3g} % closure error (drive work {:.6g} J, "
                           "impact + abrasion {:.6g} J, quadrature remainder {:.6g} J)\n",
                           100 * eb, num("/energy", "drive_work_J"),
                           num("/energy", "impact_J") + num("/energy", "abrasion_J"),
                           num("/energy", "quadrature_J"));
    if (f.exists("/wear") && f.has_attr("/wear", "steps")) {
        const std::int64_t n = f.attr_int64("/wear", "steps");
        const Real a0 = profile_area(f, "/wear/step_000");
        const Real a1 = profile_area(f, fmt::format("/wear/step_{:03}", n));
        std::string life = "no node reached wear.y_min";
        for (std::int64_t k = 0; k < n; ++k) {
            const std::string g = fmt::format("/wear/step_{:03}", k);
            if (f.has_attr(g, "nodes_at_y_min") && f.attr_int64(g, "nodes_at_y_min") > 0) {
                const Real t = num("/wear", "real_time_per_step_s");
                life =
                    fmt::format("the first node reached wear.y_min at wear step {}{}", k + 1,
                                std::isfinite(t) ? fmt::format(" (about {:.4g} h of service)",
                                                               static_cast<Real>(k + 1) * t / 3600)
                                                 : std::string());
                break;
            }
        }
        out += fmt::format("  wear             {} steps, {:.3g} % of the profile's area lost; {}\n",
                           n, std::isfinite(a0) && a0 != 0 ? 100 * (a0 - a1) / a0 : nan, life);
    }
    const std::string w = str(s, "warnings");
    const auto nw = f.has_attr(s, "n_warnings") ? f.attr_int64(s, "n_warnings") : 0;
    if (nw > 0) {
        out += fmt::format("  warnings         {}\n", nw);
        out += prefixed_lines(w, "    - ");
    } else {
        out += "  warnings         none\n";
    }
    return out;
}

} // namespace mw::sim
