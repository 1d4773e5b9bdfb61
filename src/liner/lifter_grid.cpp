#include "millwear/liner/lifter_grid.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace mw::liner {

namespace {

/// Unit factor of a column name `<prefix>_<unit>`; 0 when not recognised.
Real unit_factor(const std::string& name, const std::string& prefix) {
    if (name == prefix + "_m") return 1.0;
    if (name == prefix + "_cm") return 0.01;
    if (name == prefix + "_mm") return 0.001;
    return 0.0;
}

std::string trim(const std::string& s) {
    const auto a = s.find_first_not_of(" \t\r\n");
    if (a == std::string::npos) return {};
    const auto b = s.find_last_not_of(" \t\r\n");
    return s.substr(a, b - a + 1);
}

/// CSV lines without comments and blanks, each with its 1-based line number.
struct CsvLine {
    std::int64_t line;
    std::vector<std::string> cells;
};

std::vector<CsvLine> read_csv(const std::string& path) {
    std::ifstream f(path);
    if (!f) throw InputError(path, "file", "cannot open for reading");
    std::vector<CsvLine> out;
    std::string text;
    std::int64_t line = 0;
    while (std::getline(f, text)) {
        ++line;
        const auto hash = text.find('#');
        if (hash != std::string::npos) text.resize(hash);
        if (trim(text).empty()) continue;
        CsvLine row{line, {}};
        std::stringstream ss(text);
        for (std::string cell; std::getline(ss, cell, ',');) row.cells.push_back(trim(cell));
        if (!text.empty() && text.back() == ',') row.cells.emplace_back();
        out.push_back(std::move(row));
    }
    return out;
}

Real parse_real(const std::string& path, const std::string& column, std::int64_t line,
                const std::string& cell) {
    std::size_t used = 0;
    Real x = 0;
    try {
        x = std::stod(cell, &used);
    } catch (const std::exception&) {
        used = 0;
    }
    if (cell.empty() || used != cell.size() || !std::isfinite(x)) {
        throw InputError(path, column, "'" + cell + "' is not a finite number", line);
    }
    return x;
}

/// Linear interpolation of (xs, ys) at x (xs strictly increasing, x clamped to the range).
Real interpolate(const std::vector<Real>& xs, const std::vector<Real>& ys, Real x) {
    if (x <= xs.front()) return ys.front();
    if (x >= xs.back()) return ys.back();
    const auto it = std::upper_bound(xs.begin(), xs.end(), x);
    const auto i = static_cast<std::size_t>(it - xs.begin()) - 1;
    const Real t = (x - xs[i]) / (xs[i + 1] - xs[i]);
    return ys[i] + t * (ys[i + 1] - ys[i]);
}

void check_profile(const Profile& p) {
    if (p.s.size() < 2 || p.s.size() != p.h.size()) {
        throw InputError(p.source, "profile", "needs at least 2 (s, h) nodes");
    }
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        if (!std::isfinite(p.s[i]) || !std::isfinite(p.h[i])) {
            throw InputError(p.source, "profile", fmt::format("node {} is not finite", i));
        }
        if (i > 0 && !(p.s[i] > p.s[i - 1])) {
            throw InputError(p.source, "s",
                             fmt::format("s must increase strictly: node {} has s = {} after {}", i,
                                         p.s[i], p.s[i - 1]));
        }
    }
}

/// s nodes of a profile by the resampling rule.
std::vector<Real> s_nodes_of(const Profile& p, const GridOptions& opt) {
    if (opt.resample == Resample::keep) return p.s;
    if (opt.segments < 1) {
        throw InputError(opt.source, "lifters.segments",
                         fmt::format("must be >= 1, got {}", opt.segments));
    }
    const Real a = p.s.front(), b = p.s.back();
    std::vector<Real> nodes;
    if (opt.resample == Resample::uniform) {
        for (int k = 0; k <= opt.segments; ++k) nodes.push_back(a + (b - a) * k / opt.segments);
        nodes.back() = b;
        return nodes;
    }
    // Corners: pieces between consecutive corners (ends included).
    std::vector<int> corners(1, 0);
    for (const int c : profile_corners(p)) corners.push_back(c);
    corners.push_back(static_cast<int>(p.s.size()) - 1);
    const int pieces = static_cast<int>(corners.size()) - 1;
    if (opt.segments < pieces) {
        throw InputError(opt.source, "lifters.segments",
                         fmt::format("the profile has {} straight pieces between corners: "
                                     "segments must be >= {} with resample = corners, got {}",
                                     pieces, pieces, opt.segments));
    }
    // One cell per piece, the rest in proportion to length (largest remainder, ties to the front).
    std::vector<int> cells(static_cast<std::size_t>(pieces), 1);
    std::vector<Real> frac(static_cast<std::size_t>(pieces));
    const int extra = opt.segments - pieces;
    int given = 0;
    for (int q = 0; q < pieces; ++q) {
        const Real share = extra * (p.s[corners[q + 1]] - p.s[corners[q]]) / (b - a);
        cells[q] += static_cast<int>(std::floor(share));
        given += static_cast<int>(std::floor(share));
        frac[q] = share - std::floor(share);
    }
    while (given < extra) {
        int best = 0;
        for (int q = 1; q < pieces; ++q) best = frac[q] > frac[best] ? q : best;
        ++cells[best];
        frac[best] = -1;
        ++given;
    }
    nodes.push_back(a);
    for (int q = 0; q < pieces; ++q) {
        const Real s0 = p.s[corners[q]], s1 = p.s[corners[q + 1]];
        for (int k = 1; k <= cells[q]; ++k) {
            const Real t = 0.5 * (1.0 - std::cos(pi * k / cells[q]));
            nodes.push_back(k == cells[q] ? s1 : s0 + (s1 - s0) * t);
        }
    }
    return nodes;
}

std::vector<Real> uniform_z(Real length, int cells, const std::string& source) {
    if (!(length > 0) || !std::isfinite(length)) {
        throw InputError(source, "mill.length", fmt::format("must be > 0, got {}", length));
    }
    if (cells < 1) {
        throw InputError(source, "lifters.axial_segments",
                         fmt::format("must be >= 1, got {}", cells));
    }
    std::vector<Real> z;
    for (int j = 0; j <= cells; ++j) z.push_back(length * j / cells);
    z.back() = length;
    return z;
}

LifterGrid finish_grid(std::vector<Real> s_nodes, std::vector<Real> z_nodes, std::vector<Real> h,
                       const GridOptions& opt) {
    LifterGrid g;
    g.s_nodes = std::move(s_nodes);
    g.z_nodes = std::move(z_nodes);
    g.h = std::move(h);
    g.s.resize(g.h.size());
    for (int i = 0; i <= g.n(); ++i) {
        for (int j = 0; j <= g.m(); ++j)
            g.s[g.index(i, j)] = g.s_nodes[static_cast<std::size_t>(i)];
    }
    g.s0 = g.s;
    g.h0 = g.h;
    g.discretisation = opt.discretisation;
    g.pivot_s = opt.pivot_s;
    g.pivot_h = opt.pivot_h;
    if (g.discretisation == Discretisation::radial) {
        for (std::size_t q = 0; q < g.h.size(); ++q) {
            if (std::abs(g.pivot_h - g.h0[q]) < 1e-9 * (1.0 + std::abs(g.pivot_h))) {
                throw InputError(opt.source, "lifters.pivot",
                                 fmt::format("radial discretisation: pivot height {} m equals the "
                                             "height of node {}; the pivot must lie off the "
                                             "profile (eq. 4.17)",
                                             g.pivot_h, q));
            }
        }
    }
    return g;
}

} // namespace

std::vector<int> profile_corners(const Profile& p) {
    std::vector<int> out;
    Real scale = 0;
    for (std::size_t i = 0; i + 1 < p.s.size(); ++i) {
        scale = std::max(scale, std::abs((p.h[i + 1] - p.h[i]) / (p.s[i + 1] - p.s[i])));
    }
    for (std::size_t i = 1; i + 1 < p.s.size(); ++i) {
        const Real left = (p.h[i] - p.h[i - 1]) / (p.s[i] - p.s[i - 1]);
        const Real right = (p.h[i + 1] - p.h[i]) / (p.s[i + 1] - p.s[i]);
        if (std::abs(right - left) > 1e-9 * (1.0 + scale)) out.push_back(static_cast<int>(i));
    }
    return out;
}

Profile rectangle_profile(Real width, Real height, const std::string& source) {
    if (!(width > 0) || !std::isfinite(width)) {
        throw InputError(source, "lifters.shape.width", fmt::format("must be > 0, got {}", width));
    }
    if (!(height > 0) || !std::isfinite(height)) {
        throw InputError(source, "lifters.shape.height",
                         fmt::format("must be > 0, got {}", height));
    }
    return Profile{{0.0, width}, {height, height}, source};
}

Profile trapezoid_profile(Real base_width, Real height, Real front_angle_deg, Real back_angle_deg,
                          const std::string& source) {
    if (!(base_width > 0) || !std::isfinite(base_width)) {
        throw InputError(source, "lifters.shape.width",
                         fmt::format("must be > 0, got {}", base_width));
    }
    if (!(height > 0) || !std::isfinite(height)) {
        throw InputError(source, "lifters.shape.height",
                         fmt::format("must be > 0, got {}", height));
    }
    for (const auto& [angle, key] :
         {std::pair{front_angle_deg, "front_angle"}, std::pair{back_angle_deg, "back_angle"}}) {
        if (!(angle > 0 && angle <= 90)) {
            throw InputError(source, std::string("lifters.shape.") + key,
                             fmt::format("must be in (0, 90] degrees, got {}", angle));
        }
    }
    const Real run_front =
        front_angle_deg == 90 ? 0 : height / std::tan(front_angle_deg * pi / 180);
    const Real run_back = back_angle_deg == 90 ? 0 : height / std::tan(back_angle_deg * pi / 180);
    const Real top = base_width - run_front - run_back;
    if (!(top > 1e-9 * base_width)) {
        throw InputError(source, "lifters.shape.width",
                         fmt::format("base width {} m is too narrow for height {} m at these "
                                     "angles: the top would be {} m (must be > 0)",
                                     base_width, height, top));
    }
    Profile p{{}, {}, source};
    if (run_front > 0) {
        p.s.push_back(0);
        p.h.push_back(0);
    }
    p.s.push_back(run_front);
    p.h.push_back(height);
    p.s.push_back(base_width - run_back);
    p.h.push_back(height);
    if (run_back > 0) {
        p.s.push_back(base_width);
        p.h.push_back(0);
    }
    return p;
}

Profile read_profile_csv(const std::string& path) {
    const auto rows = read_csv(path);
    if (rows.empty()) throw InputError(path, "header", "empty profile table");
    const auto& head = rows.front();
    if (head.cells.size() != 2) {
        throw InputError(path, "header",
                         "need exactly two columns: s_m,h_m | s_mm,h_mm | s_cm,h_cm", head.line);
    }
    const Real fs = unit_factor(head.cells[0], "s"), fh = unit_factor(head.cells[1], "h");
    if (fs == 0) {
        throw InputError(path, head.cells[0],
                         "unknown column: the first column must be s_m, s_mm or s_cm", head.line);
    }
    if (fh == 0) {
        throw InputError(path, head.cells[1],
                         "unknown column: the second column must be h_m, h_mm or h_cm", head.line);
    }
    Profile p{{}, {}, path};
    for (std::size_t r = 1; r < rows.size(); ++r) {
        const auto& row = rows[r];
        if (row.cells.size() != 2) {
            throw InputError(path, "row", fmt::format("need 2 values, got {}", row.cells.size()),
                             row.line);
        }
        const Real s = fs * parse_real(path, head.cells[0], row.line, row.cells[0]);
        const Real h = fh * parse_real(path, head.cells[1], row.line, row.cells[1]);
        if (!p.s.empty() && !(s > p.s.back())) {
            throw InputError(path, head.cells[0],
                             fmt::format("s must increase strictly down the table: {} m after {} m",
                                         s, p.s.back()),
                             row.line);
        }
        p.s.push_back(s);
        p.h.push_back(h);
    }
    if (p.s.size() < 2) throw InputError(path, "rows", "need at least 2 (s, h) rows");
    return p;
}

HeightTable read_height_table_csv(const std::string& path) {
    const auto rows = read_csv(path);
    if (rows.size() < 3) throw InputError(path, "rows", "need a header row and >= 2 s rows");
    const auto& head = rows.front();
    if (head.cells.size() < 3) {
        throw InputError(path, "header", "need s_<unit> and at least two z values", head.line);
    }
    const Real f = unit_factor(head.cells[0], "s");
    if (f == 0) {
        throw InputError(path, head.cells[0], "unknown column: must be s_m, s_mm or s_cm",
                         head.line);
    }
    HeightTable t;
    t.source = path;
    for (std::size_t c = 1; c < head.cells.size(); ++c) {
        const Real z =
            f * parse_real(path, fmt::format("z column {}", c), head.line, head.cells[c]);
        if (!t.z.empty() && !(z > t.z.back())) {
            throw InputError(path, fmt::format("z column {}", c), "z must increase strictly",
                             head.line);
        }
        t.z.push_back(z);
    }
    for (std::size_t r = 1; r < rows.size(); ++r) {
        const auto& row = rows[r];
        if (row.cells.size() != head.cells.size()) {
            throw InputError(
                path, "row",
                fmt::format("need {} values, got {}", head.cells.size(), row.cells.size()),
                row.line);
        }
        const Real s = f * parse_real(path, head.cells[0], row.line, row.cells[0]);
        if (!t.s.empty() && !(s > t.s.back())) {
            throw InputError(path, head.cells[0], "s must increase strictly down the table",
                             row.line);
        }
        t.s.push_back(s);
        for (std::size_t c = 1; c < row.cells.size(); ++c) {
            t.h.push_back(
                f * parse_real(path, fmt::format("h at z column {}", c), row.line, row.cells[c]));
        }
    }
    return t;
}

LifterGrid make_grid(const Profile& profile, Real length, const GridOptions& opt) {
    check_profile(profile);
    std::vector<Real> s_nodes = s_nodes_of(profile, opt);
    std::vector<Real> z_nodes = uniform_z(length, opt.axial_segments, opt.source);
    std::vector<Real> h;
    h.reserve(s_nodes.size() * z_nodes.size());
    for (const Real s : s_nodes) {
        const Real hs = interpolate(profile.s, profile.h, s);
        for (std::size_t j = 0; j < z_nodes.size(); ++j) h.push_back(hs);
    }
    return finish_grid(std::move(s_nodes), std::move(z_nodes), std::move(h), opt);
}

LifterGrid make_grid(const HeightTable& table, Real length, const GridOptions& opt) {
    const std::size_t nz = table.z.size();
    if (table.s.size() < 2 || nz < 2 || table.h.size() != table.s.size() * nz) {
        throw InputError(table.source, "table", "need >= 2 s rows, >= 2 z columns, full rows");
    }
    if (!(length > 0)) {
        throw InputError(table.source, "mill.length", fmt::format("must be > 0, got {}", length));
    }
    if (std::abs(table.z.front()) > 1e-9 * length ||
        std::abs(table.z.back() - length) > 1e-9 * length) {
        throw InputError(
            table.source, "z",
            fmt::format("z columns must run from 0 to the mill length {} m, got {} .. {}", length,
                        table.z.front(), table.z.back()));
    }
    Profile mean{table.s, std::vector<Real>(table.s.size(), 0.0), table.source};
    for (std::size_t i = 0; i < table.s.size(); ++i) {
        for (std::size_t j = 0; j < nz; ++j)
            mean.h[i] += table.h[i * nz + j] / static_cast<Real>(nz);
    }
    check_profile(mean);
    std::vector<Real> s_nodes = s_nodes_of(mean, opt);
    std::vector<Real> z_nodes;
    if (opt.resample == Resample::keep) {
        for (std::size_t j = 0; j < nz; ++j) {
            z_nodes.push_back(j == 0 ? 0.0 : (j + 1 == nz ? length : table.z[j]));
        }
    } else {
        z_nodes = uniform_z(length, opt.axial_segments, opt.source);
    }
    std::vector<Real> column(table.s.size()), h;
    std::vector<Real> zs(table.z);
    for (const Real s : s_nodes) {
        std::vector<Real> along_z(nz);
        for (std::size_t j = 0; j < nz; ++j) {
            for (std::size_t i = 0; i < table.s.size(); ++i) column[i] = table.h[i * nz + j];
            along_z[j] = interpolate(table.s, column, s);
        }
        for (const Real z : z_nodes) h.push_back(interpolate(zs, along_z, z));
    }
    return finish_grid(std::move(s_nodes), std::move(z_nodes), std::move(h), opt);
}

void LifterGrid::set_heights(std::span<const Real> heights) {
    if (heights.size() != h.size()) {
        throw std::invalid_argument(fmt::format("LifterGrid::set_heights: got {} heights, need {}",
                                                heights.size(), h.size()));
    }
    for (std::size_t q = 0; q < h.size(); ++q) {
        if (!std::isfinite(heights[q])) {
            throw std::invalid_argument(
                fmt::format("LifterGrid::set_heights: height {} is not finite", q));
        }
        h[q] = heights[q];
        if (discretisation == Discretisation::radial) {
            s[q] = pivot_s + (heights[q] - pivot_h) * (pivot_s - s0[q]) / (pivot_h - h0[q]);
        }
    }
}

std::vector<Real> shell_floor(const LifterGrid& grid) {
    std::vector<Real> f(grid.h.size(), -std::numeric_limits<Real>::infinity());
    for (int j = 0; j <= grid.m(); ++j) {
        f[grid.index(0, j)] = 0;
        f[grid.index(grid.n(), j)] = 0;
    }
    return f;
}

} // namespace mw::liner
