#include "millwear/liner/lifter_grid.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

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
            const Real t = opt.spacing == Spacing::uniform
                               ? static_cast<Real>(k) / cells[q]
                               : 0.5 * (1.0 - std::cos(pi * k / cells[q]));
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

Real interpolate(std::span<const Real> xs, std::span<const Real> ys, Real x) {
    if (x <= xs.front()) return ys.front();
    if (x >= xs.back()) return ys.back();
    const auto it = std::upper_bound(xs.begin(), xs.end(), x);
    const auto i = static_cast<std::size_t>(it - xs.begin()) - 1;
    const Real t = (x - xs[i]) / (xs[i + 1] - xs[i]);
    return ys[i] + t * (ys[i + 1] - ys[i]);
}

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

namespace {

/// What a column of a height file holds, from its header name.
enum class Col { s, z, h, h_old, other };

/// The meaning and unit factor of a header name: s, z and h with a unit suffix (_m, _mm, _cm),
/// and the names `millwear wear` reads and writes, in metres: s, z, y (heights in), y_new (new
/// heights) and y_old (the heights before, not a profile).
std::pair<Col, Real> column_of(const std::string& name) {
    if (name == "s") return {Col::s, 1.0};
    if (name == "z") return {Col::z, 1.0};
    if (name == "y" || name == "y_new") return {Col::h, 1.0};
    if (name == "y_old") return {Col::h_old, 1.0};
    for (const auto& [prefix, col] :
         {std::pair{"s", Col::s}, std::pair{"z", Col::z}, std::pair{"h", Col::h}})
        if (const Real f = unit_factor(name, prefix); f != 0) return {col, f};
    return {Col::other, 0.0};
}

constexpr const char* profile_headers =
    "s_m,h_m | s_mm,h_mm | s_cm,h_cm (units may differ), or the `millwear wear` files s,y and "
    "s,y_old,y_new (metres; y_new is taken)";
constexpr const char* long_table_headers =
    "s_<unit>,z_<unit>,h_<unit> (unit m, mm or cm), or the `millwear wear` files s,z,y and "
    "s,z,y_old,y_new (metres; y_new is taken)";

/// Columns of a named-column height file: one s, at most one z, one height; a y_old column only
/// beside y_new. Returns the indices and unit factors; -1 for an absent z.
struct Columns {
    int s = -1, z = -1, h = -1;
    Real fs = 0, fz = 0, fh = 0;
};

Columns named_columns(const std::string& path, const CsvLine& head, const char* allowed) {
    Columns c;
    bool has_new = false, has_old = false;
    for (std::size_t k = 0; k < head.cells.size(); ++k) {
        const std::string& name = head.cells[k];
        const auto [col, f] = column_of(name);
        int* slot = col == Col::s ? &c.s : col == Col::z ? &c.z : col == Col::h ? &c.h : nullptr;
        Real* unit = col == Col::s ? &c.fs : col == Col::z ? &c.fz : &c.fh;
        if (col == Col::other)
            throw InputError(path, name.empty() ? fmt::format("column {}", k + 1) : name,
                             fmt::format("unknown column; the header must be {}", allowed),
                             head.line);
        if (col == Col::h_old) {
            has_old = true;
            continue;
        }
        if (name == "y_new") has_new = true;
        if (*slot >= 0)
            throw InputError(path, name,
                             fmt::format("a second {} column (the first is \"{}\"); the header "
                                         "must be {}",
                                         col == Col::s   ? "s"
                                         : col == Col::z ? "z"
                                                         : "height",
                                         head.cells[static_cast<std::size_t>(*slot)], allowed),
                             head.line);
        *slot = static_cast<int>(k);
        *unit = f;
    }
    if (has_old != has_new)
        throw InputError(path, has_old ? "y_old" : "y_new",
                         "y_old and y_new come together (the `millwear wear` output)", head.line);
    if (c.s < 0)
        throw InputError(path, "header",
                         fmt::format("no s column; the header must be "
                                     "{}",
                                     allowed),
                         head.line);
    if (c.h < 0)
        throw InputError(path, "header",
                         fmt::format("no height column; the header must be {}", allowed),
                         head.line);
    return c;
}

Real cell_value(const std::string& path, const CsvLine& head, const CsvLine& row, int k,
                Real factor) {
    const auto kk = static_cast<std::size_t>(k);
    return factor * parse_real(path, head.cells[kk], row.line, row.cells[kk]);
}

void check_row_width(const std::string& path, const CsvLine& head, const CsvLine& row) {
    if (row.cells.size() != head.cells.size()) {
        throw InputError(path, "row",
                         fmt::format("need {} values (the header's columns), got {}",
                                     head.cells.size(), row.cells.size()),
                         row.line);
    }
}

bool numeric_cell(const std::string& cell) {
    std::size_t used = 0;
    try {
        (void)std::stod(cell, &used);
    } catch (const std::exception&) {
        return false;
    }
    return used == cell.size();
}

} // namespace

Profile read_profile_csv(const std::string& path) {
    const auto rows = read_csv(path);
    if (rows.empty()) throw InputError(path, "header", "empty profile table");
    const auto& head = rows.front();
    const Columns c = named_columns(path, head, profile_headers);
    if (c.z >= 0)
        throw InputError(path, head.cells[static_cast<std::size_t>(c.z)],
                         "a z column: this is a 3D height table (one height per s and z); give "
                         "it as lifters.height_grid, not lifters.profile",
                         head.line);
    Profile p{{}, {}, path};
    for (std::size_t r = 1; r < rows.size(); ++r) {
        const auto& row = rows[r];
        check_row_width(path, head, row);
        const Real s = cell_value(path, head, row, c.s, c.fs);
        const Real h = cell_value(path, head, row, c.h, c.fh);
        if (!p.s.empty() && !(s > p.s.back())) {
            throw InputError(path, head.cells[static_cast<std::size_t>(c.s)],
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

namespace {

/// A height table written one node per row (s, z, h columns, rows in any order, a full grid).
HeightTable read_long_table(const std::string& path, const std::vector<CsvLine>& rows) {
    const auto& head = rows.front();
    const Columns c = named_columns(path, head, long_table_headers);
    if (c.z < 0)
        throw InputError(path, "header",
                         fmt::format("no z column: a 2D profile (s, h) is given as "
                                     "lifters.profile; a height table's header is {}, or s_<unit> "
                                     "followed by the z values",
                                     long_table_headers),
                         head.line);
    struct Node {
        Real s, z, h;
        std::int64_t line;
    };
    std::vector<Node> nodes;
    for (std::size_t r = 1; r < rows.size(); ++r) {
        const auto& row = rows[r];
        check_row_width(path, head, row);
        nodes.push_back({cell_value(path, head, row, c.s, c.fs),
                         cell_value(path, head, row, c.z, c.fz),
                         cell_value(path, head, row, c.h, c.fh), row.line});
    }
    HeightTable t;
    t.source = path;
    for (const Node& n : nodes) {
        t.s.push_back(n.s);
        t.z.push_back(n.z);
    }
    for (auto* v : {&t.s, &t.z}) {
        std::sort(v->begin(), v->end());
        v->erase(std::unique(v->begin(), v->end()), v->end());
    }
    if (t.s.size() < 2 || t.z.size() < 2)
        throw InputError(path, "rows",
                         fmt::format("need at least 2 distinct s and 2 distinct z values, got {} "
                                     "and {}",
                                     t.s.size(), t.z.size()));
    const std::size_t nz = t.z.size();
    if (nodes.size() != t.s.size() * nz)
        throw InputError(path, "rows",
                         fmt::format("need one row per node of the {} x {} (s, z) grid, i.e. {} "
                                     "rows, got {}",
                                     t.s.size(), nz, t.s.size() * nz, nodes.size()));
    t.h.assign(t.s.size() * nz, std::numeric_limits<Real>::quiet_NaN());
    for (const Node& n : nodes) {
        const auto i =
            static_cast<std::size_t>(std::lower_bound(t.s.begin(), t.s.end(), n.s) - t.s.begin());
        const auto j =
            static_cast<std::size_t>(std::lower_bound(t.z.begin(), t.z.end(), n.z) - t.z.begin());
        if (!std::isnan(t.h[i * nz + j]))
            throw InputError(path, head.cells[static_cast<std::size_t>(c.s)],
                             fmt::format("the node s = {} m, z = {} m is given twice", n.s, n.z),
                             n.line);
        t.h[i * nz + j] = n.h;
    }
    return t;
}

} // namespace

bool is_height_table_csv(const std::string& path) {
    const auto rows = read_csv(path);
    if (rows.empty()) return false;
    const auto& head = rows.front().cells;
    if (std::any_of(head.begin(), head.end(),
                    [](const std::string& c) { return column_of(c).first == Col::z; }))
        return true;
    return head.size() >= 3 && std::all_of(head.begin() + 1, head.end(), numeric_cell);
}

HeightTable read_height_table_csv(const std::string& path) {
    const auto rows = read_csv(path);
    if (rows.empty()) throw InputError(path, "header", "empty height table");
    const auto& head = rows.front();
    // One node per row when the header names its columns; a matrix when the cells after the
    // first are the z values.
    const bool matrix = head.cells.size() >= 3 &&
                        std::all_of(head.cells.begin() + 1, head.cells.end(), numeric_cell);
    if (!matrix) return read_long_table(path, rows);
    if (rows.size() < 3) throw InputError(path, "rows", "need a header row and >= 2 s rows");
    const Real f = unit_factor(head.cells[0], "s");
    if (f == 0) {
        throw InputError(path, head.cells[0],
                         fmt::format("unknown column: a matrix table starts with s_m, s_mm or "
                                     "s_cm, then the z values; a table of one node per row "
                                     "has the header {}",
                                     long_table_headers),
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
