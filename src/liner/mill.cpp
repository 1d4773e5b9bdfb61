#include "millwear/liner/mill.hpp"

#include "millwear/core/error.hpp"
#include "millwear/geometry/mesh_check.hpp"
#include "millwear/liner/cell_triangles.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <utility>

namespace mw::liner {

namespace {

/// Anticlockwise rotation about z by angle a (mill angle theta -> theta + a).
Vec3 rotate_z(const Vec3& p, Real a) {
    const Real c = std::cos(a), s = std::sin(a);
    return {c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z()};
}

/// (c x - s y, s x + c y, z): rotate_z(p, a) with c = cos(a), s = sin(a) given.
Vec3 rotate_cs(const Vec3& p, Real c, Real s) {
    return {c * p.x() - s * p.y(), s * p.x() + c * p.y(), p.z()};
}

/// Bound on |approx_atan2(y, x) - atan2(y, x)| [rad]: 26 times the largest error of the
/// polynomial measured on 2e7 points of [0, 1] (3.8e-8 rad), far above the round-off.
constexpr Real atan2_error = 1e-6;

/// atan2(y, x) [rad] in (-pi, pi] to within atan2_error (0 at the origin): octant reduction and
/// the 8-term odd polynomial of Abramowitz & Stegun 4.4.49 for atan on [0, 1]; several times
/// cheaper than std::atan2, for lookups that widen their margin by atan2_error.
Real approx_atan2(Real y, Real x) {
    const Real ax = std::abs(x), ay = std::abs(y);
    const Real hi = std::max(ax, ay), lo = std::min(ax, ay);
    if (!(hi > 0)) return 0;
    const Real a = lo / hi, a2 = a * a;
    Real t = -0.0040540580;
    t = t * a2 + 0.0218612288;
    t = t * a2 - 0.0559098861;
    t = t * a2 + 0.0964200441;
    t = t * a2 - 0.1390853351;
    t = t * a2 + 0.1994653599;
    t = t * a2 - 0.3332985605;
    t = t * a2 + 0.9999993329;
    t *= a;
    if (ay > ax) t = pi / 2 - t;
    if (x < 0) t = pi - t;
    return y < 0 ? -t : t;
}

/// x wrapped into [lo, lo + period).
Real wrap(Real x, Real lo, Real period) {
    Real y = std::fmod(x - lo, period);
    if (y < 0) y += period;
    return lo + y;
}

} // namespace

MillLiner::MillLiner(const MillConfig& cfg)
    : MillLiner(cfg, LifterGrid{}) {}

namespace {
/// A new MillLiner::revision() number (process-wide, so two liners never share one).
std::uint64_t next_revision() {
    static std::atomic<std::uint64_t> counter{0};
    return ++counter;
}
} // namespace

MillLiner::MillLiner(const MillConfig& cfg, LifterGrid grid)
    : MillLiner(
          cfg,
          [&] {
              std::vector<LifterGrid> one;
              one.push_back(std::move(grid));
              return one;
          }(),
          std::vector<int>{0}) {}

MillLiner::MillLiner(const MillConfig& cfg, std::vector<LifterGrid> kinds, std::vector<int> pattern)
    : cfg_(cfg)
    , R_(cfg.radius)
    , L_(cfg.length)
    , theta0_(cfg.theta0_deg * pi / 180)
    , pattern_(std::move(pattern))
    , revision_(next_revision()) {
    const std::string& src = cfg_.source;
    if (!(R_ > 0) || !std::isfinite(R_)) {
        throw InputError(src, "mill.diameter", fmt::format("must be > 0, got radius {}", R_));
    }
    if (!(L_ > 0) || !std::isfinite(L_)) {
        throw InputError(src, "mill.length", fmt::format("must be > 0, got {}", L_));
    }
    if (cfg_.n_lifters < 0) {
        throw InputError(src, "lifters.count", fmt::format("must be >= 0, got {}", cfg_.n_lifters));
    }
    if (!(cfg_.clearance >= 0 && cfg_.clearance < R_)) {
        throw InputError(src, "lifters.clearance",
                         fmt::format("must be in [0, R = {}) m, got {}", R_, cfg_.clearance));
    }
    if (!std::isfinite(theta0_)) throw InputError(src, "lifters.theta0", "must be finite");
    if (!(cfg_.smooth_fold_deg >= 0 && cfg_.smooth_fold_deg < 90)) {
        throw InputError(src, "contact.smooth_fold_deg",
                         fmt::format("must be in [0, 90), got {}", cfg_.smooth_fold_deg));
    }
    if (kinds.empty()) throw InputError(src, "lifters.kinds", "needs at least one lifter kind");
    const auto n_kinds = static_cast<int>(kinds.size());
    if (pattern_.empty())
        throw InputError(src, "lifters.pattern", "must list at least one lifter kind");
    for (std::size_t q = 0; q < pattern_.size(); ++q) {
        if (pattern_[q] < 0 || pattern_[q] >= n_kinds)
            throw InputError(src, fmt::format("lifters.pattern.{}", q),
                             fmt::format("kind {} must be in [0, {}] (the [[lifters.kinds]])",
                                         pattern_[q], n_kinds - 1));
    }
    kinds_.clear();
    kinds_.resize(kinds.size());
    for (std::size_t q = 0; q < kinds.size(); ++q) kinds_[q].grid = std::move(kinds[q]);
    wall_free_radius_ = R_;
    if (cfg_.n_lifters == 0) return;
    kind_of_.resize(static_cast<std::size_t>(cfg_.n_lifters));
    for (int k = 0; k < cfg_.n_lifters; ++k)
        kind_of_[static_cast<std::size_t>(k)] =
            pattern_[static_cast<std::size_t>(k) % pattern_.size()];
    for (int q = 0; q < n_kinds; ++q) validate_grid(q);
    for (int q = 0; q < n_kinds && n_kinds > 1; ++q) {
        const LifterGrid& g = kinds_[static_cast<std::size_t>(q)].grid;
        for (int j = 0; j <= g.m(); ++j) {
            for (const int i : {0, g.n()}) {
                const bool flank = i == 0 ? leading_flank_ : trailing_flank_;
                if (flank && g.h[g.index(i, j)] < 0)
                    throw InputError(src, fmt::format("lifters.kinds.{}", q),
                                     fmt::format("end node ({}, {}) is below the shell (h = {:.6g} "
                                                 "m) where another kind has a flank: an end node "
                                                 "must be on or above the shell",
                                                 i, j, g.h[g.index(i, j)]));
            }
        }
    }
    // Width of the envelope of every kind against the pitch: neighbours of any kinds do not
    // overlap.
    Real s_min = 1e300, s_max = -1e300;
    for (const Kind& kd : kinds_) {
        for (const Real sq : kd.grid.s) {
            s_min = std::min(s_min, sq);
            s_max = std::max(s_max, sq);
        }
    }
    const Real pitch_arc = 2 * pi * R_ / cfg_.n_lifters;
    if (!(s_max - s_min < pitch_arc)) {
        throw InputError(
            src, "lifters",
            fmt::format("lifter width {:.6g} m must be less than its pitch 2 pi R / N = "
                        "{:.6g} m (R = {} m, N = {}){}",
                        s_max - s_min, pitch_arc, R_, cfg_.n_lifters,
                        n_kinds > 1 ? " (the span of every lifter kind)" : ""));
    }
    for (int q = 0; q < n_kinds; ++q) {
        const std::string problem = build(q);
        if (!problem.empty()) {
            throw InputError(src, n_kinds > 1 ? fmt::format("lifters.kinds.{}", q) : "lifters",
                             "invalid lifter mesh: " + problem);
        }
    }
}

void MillLiner::validate_grid(int kind) {
    const std::string& src = cfg_.source;
    const LifterGrid& g = kinds_[static_cast<std::size_t>(kind)].grid;
    const bool several = kinds_.size() > 1;
    // the key of a problem of this kind's profile: itself with one kind, lifters.kinds.K else
    auto key = [&](const char* one) {
        return several ? fmt::format("lifters.kinds.{}", kind) : std::string(one);
    };
    if (g.n() < 1 || g.m() < 1 || g.h.size() != g.index(g.n(), g.m()) + 1 ||
        g.s.size() != g.h.size()) {
        throw InputError(src, key("lifters"), "lifter grid needs >= 2 s nodes and >= 2 z nodes");
    }
    if (std::abs(g.z_nodes.front()) > 1e-9 * L_ || std::abs(g.z_nodes.back() - L_) > 1e-9 * L_) {
        throw InputError(src, several ? key("") : std::string("lifters.axial_segments"),
                         fmt::format("the lifter grid must run from z = 0 to the mill length {} m, "
                                     "got {} .. {}",
                                     L_, g.z_nodes.front(), g.z_nodes.back()));
    }
    for (int j = 1; j <= g.m(); ++j) {
        if (!(g.z_nodes[j] > g.z_nodes[j - 1])) {
            throw InputError(src, several ? key("") : std::string("lifters.axial_segments"),
                             "z nodes must increase strictly");
        }
    }
    const Real tiny = 1e-12 * R_;
    int lead = 0, trail = 0;
    for (int j = 0; j <= g.m(); ++j) {
        lead += g.h0[g.index(0, j)] > tiny ? 1 : 0;
        trail += g.h0[g.index(g.n(), j)] > tiny ? 1 : 0;
    }
    if ((lead != 0 && lead != g.m() + 1) || (trail != 0 && trail != g.m() + 1)) {
        throw InputError(src, key("lifters.profile"),
                         "the first (last) profile node must be above the shell (h > 0) at every "
                         "z, or on the shell (h = 0) at every z");
    }
    // Every kind has the flanks that any kind has (the same local facets): a kind whose end
    // nodes are on the shell has zero-area flank facets there, as a flank worn to the shell.
    leading_flank_ = (kind > 0 && leading_flank_) || lead > 0;
    trailing_flank_ = (kind > 0 && trailing_flank_) || trail > 0;
    if (kind > 0) {
        const LifterGrid& g0 = kinds_[0].grid;
        if (g.n() != g0.n() || g.m() != g0.m())
            throw InputError(src, key(""),
                             fmt::format("the grid has (n, m) = ({}, {}) cells, kind 0 has ({}, "
                                         "{}): every lifter kind needs the same wear grid "
                                         "dimensions (lifters.segments, lifters.axial_segments)",
                                         g.n(), g.m(), g0.n(), g0.m()));
        for (int j = 0; j <= g.m(); ++j)
            if (std::abs(g.z_nodes[j] - g0.z_nodes[j]) > 1e-9 * L_)
                throw InputError(src, key(""),
                                 fmt::format("z node {} is at {} m, kind 0's at {} m: every "
                                             "lifter kind needs the same z nodes",
                                             j, g.z_nodes[j], g0.z_nodes[j]));
    }
    for (int i = 0; i <= g.n(); ++i) {
        for (int j = 0; j <= g.m(); ++j) {
            const Real h = g.h[g.index(i, j)];
            if (!(h < R_ - cfg_.clearance) || !std::isfinite(h)) {
                throw InputError(src, key("lifters"),
                                 fmt::format("lifter height {:.6g} m at node ({}, {}) must be less "
                                             "than R - clearance = {:.6g} m",
                                             h, i, j, R_ - cfg_.clearance));
            }
            if (i > 0 && !(g.s[g.index(i, j)] > g.s[g.index(i - 1, j)])) {
                throw InputError(src, key("lifters.profile"),
                                 fmt::format("s must increase strictly from the leading edge: node "
                                             "{} has s = {} m after {} m",
                                             i, g.s[g.index(i, j)], g.s[g.index(i - 1, j)]));
            }
        }
    }
}

std::string MillLiner::build(int kind) {
    revision_ = next_revision();
    Kind& kd = kinds_[static_cast<std::size_t>(kind)];
    const LifterGrid& g = kd.grid;
    const int n = g.n(), m = g.m();
    auto node_point = [&](Real s, Real h, Real z) {
        const Real th = theta0_ - s / R_, rho = R_ - h;
        return Vec3(-rho * std::sin(th), rho * std::cos(th), z);
    };
    std::vector<Real> v;
    std::vector<Real> vs; // s coordinate of every vertex
    auto add_vertex = [&](Real s, Real h, Real z) {
        const Vec3 p = node_point(s, h, z);
        v.insert(v.end(), {p.x(), p.y(), p.z()});
        vs.push_back(s);
    };
    for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= m; ++j) {
            add_vertex(g.s[g.index(i, j)], g.h[g.index(i, j)], g.z_nodes[j]);
        }
    }
    const int top = (n + 1) * (m + 1);
    const int lead_base = top;
    const int trail_base = top + (leading_flank_ ? m + 1 : 0);
    if (leading_flank_) {
        for (int j = 0; j <= m; ++j) add_vertex(g.s[g.index(0, j)], 0, g.z_nodes[j]);
    }
    if (trailing_flank_) {
        for (int j = 0; j <= m; ++j) add_vertex(g.s[g.index(n, j)], 0, g.z_nodes[j]);
    }
    auto P = [&](int i, int j) { return i * (m + 1) + j; };
    std::vector<geometry::Triangle> tris;
    std::vector<FacetInfo> info;
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < m; ++j) {
            for (const auto& t : cell_triangles) { // the cell's two triangles, as V' cuts it
                geometry::Triangle tri{};
                for (int k = 0; k < 3; ++k) {
                    const auto& d = cell_corner_offset[static_cast<std::size_t>(t[k])];
                    tri[k] = P(i + d[0], j + d[1]);
                }
                tris.push_back(tri);
                info.push_back({0, i, j, 0});
            }
        }
    }
    // A flank whose end node has worn down to the shell at z node j has no height there. Its
    // shell vertex at j and the end node are then one point: the facets of the flank that
    // contain both have no area and drop out, and the others use the end node in place of the
    // shell vertex. Two vertices at one point would make the facets around it touch without
    // sharing a vertex, which the mesh check reports as self-intersecting facet pairs.
    const Real gone = 1e-12 * R_;
    std::vector<char> vanished(tris.size(), 0);
    auto add_flank = [&](geometry::Triangle tri, int end_i, int first, int cell_i, int j) {
        char no_area = 0;
        for (int& q : tri) {
            if (q < first || q > first + m) continue; // not one of this flank's shell vertices
            const int jq = q - first;
            if (g.h[g.index(end_i, jq)] > gone) continue;
            const int node = P(end_i, jq);
            if (std::find(tri.begin(), tri.end(), node) != tri.end())
                no_area = 1;
            else
                q = node;
        }
        tris.push_back(tri);
        vanished.push_back(no_area);
        info.push_back({0, cell_i, j, 0});
    };
    if (leading_flank_) {
        for (int j = 0; j < m; ++j) {
            add_flank({lead_base + j, P(0, j), lead_base + j + 1}, 0, lead_base, -1, j);
            add_flank({P(0, j), P(0, j + 1), lead_base + j + 1}, 0, lead_base, -1, j);
        }
    }
    if (trailing_flank_) {
        for (int j = 0; j < m; ++j) {
            add_flank({trail_base + j, trail_base + j + 1, P(n, j)}, n, trail_base, n, j);
            add_flank({P(n, j), trail_base + j + 1, P(n, j + 1)}, n, trail_base, n, j);
        }
    }
    geometry::SurfaceMesh mesh(std::move(v), std::move(tris), cfg_.smooth_fold_deg * pi / 180);
    // Orientation: top facets face the axis, the leading flank faces the rotation (+e_theta),
    // the trailing flank faces against it. Zero-area flank facets (a flank worn to the shell)
    // are kept in the numbering but left out of the checks and the lookup.
    const Real tiny_area = 1e-14 * R_ * R_;
    std::vector<char> active(static_cast<std::size_t>(mesh.n_triangles()), 1);
    std::vector<geometry::Triangle> checked;
    int inverted = 0;
    for (int t = 0; t < mesh.n_triangles(); ++t) {
        const auto& tri = mesh.triangle(t);
        const Vec3 c = (mesh.vertex(tri[0]) + mesh.vertex(tri[1]) + mesh.vertex(tri[2])) / 3;
        const Real rho = std::hypot(c.x(), c.y());
        const Vec3 e_rho(c.x() / rho, c.y() / rho, 0), e_theta(-c.y() / rho, c.x() / rho, 0);
        info[t].area = mesh.area(t);
        const bool flank = info[t].i < 0 || info[t].i >= n;
        if (flank && (info[t].area <= tiny_area || vanished[static_cast<std::size_t>(t)])) {
            active[t] = 0;
            continue;
        }
        const Vec3 nn = mesh.normal(t);
        const Real facing = info[t].i < 0    ? nn.dot(e_theta)
                            : info[t].i >= n ? -nn.dot(e_theta)
                                             : -nn.dot(e_rho);
        if (!(facing > 0)) ++inverted;
        checked.push_back(tri);
    }
    if (inverted > 0) {
        return fmt::format("{} facet(s) inverted (normal not facing the charge): nodes crossed "
                           "or s not increasing",
                           inverted);
    }
    const geometry::MeshCheck chk = geometry::check_mesh_cgal(mesh.vertices(), checked);
    if (!chk.valid()) return chk.describe();

    // Accept: facet table, bins, radii.
    kd.reference = std::move(mesh);
    kd.facets = std::move(info); // its lifters' (lifter 0's numbers: facet() sets the lifter)
    kd.h_max = *std::max_element(g.h.begin(), g.h.end());
    kd.wall_free_radius = R_;
    const geometry::SurfaceMesh& ref = kd.reference;
    for (int t = 0; t < ref.n_triangles(); ++t) {
        if (!active[t]) continue;
        const auto& tri = ref.triangle(t);
        auto flat = [&](int k) {
            const auto p = ref.vertex(tri[k]);
            return Vec3(p.x(), p.y(), 0);
        };
        const auto cp = geometry::closest_point_triangle(Vec3::Zero(), flat(0), flat(1), flat(2));
        kd.wall_free_radius = std::min(kd.wall_free_radius, cp.point.norm() * (1 - 1e-12));
    }
    const Real s_lo = *std::min_element(vs.begin(), vs.end());
    const Real s_hi = *std::max_element(vs.begin(), vs.end());
    kd.bins_s = std::max(1, n);
    kd.bins_z = std::max(1, m);
    kd.bin_s0 = s_lo;
    kd.bin_ds = s_hi > s_lo ? (s_hi - s_lo) / kd.bins_s : 1;
    kd.bin_dz = L_ / kd.bins_z;
    auto bin_s = [&](Real s) {
        return std::clamp(static_cast<int>(std::floor((s - kd.bin_s0) / kd.bin_ds)), 0,
                          kd.bins_s - 1);
    };
    auto bin_z = [&](Real z) {
        return std::clamp(static_cast<int>(std::floor(z / kd.bin_dz)), 0, kd.bins_z - 1);
    };
    std::vector<std::vector<int>> bins(static_cast<std::size_t>(kd.bins_s * kd.bins_z));
    for (int t = 0; t < ref.n_triangles(); ++t) {
        if (!active[t]) continue;
        const auto& tri = ref.triangle(t);
        Real a0 = 1e300, a1 = -1e300, z0 = 1e300, z1 = -1e300;
        for (const int q : tri) {
            a0 = std::min(a0, vs[q]);
            a1 = std::max(a1, vs[q]);
            z0 = std::min(z0, ref.vertex(q).z());
            z1 = std::max(z1, ref.vertex(q).z());
        }
        for (int bs = bin_s(a0); bs <= bin_s(a1); ++bs) {
            for (int bz = bin_z(z0); bz <= bin_z(z1); ++bz) bins[bs * kd.bins_z + bz].push_back(t);
        }
    }
    kd.bin_start.assign(1, 0);
    kd.bin_facets.clear();
    for (const auto& b : bins) {
        kd.bin_facets.insert(kd.bin_facets.end(), b.begin(), b.end());
        kd.bin_start.push_back(static_cast<int>(kd.bin_facets.size()));
    }
    refresh_aggregates();
    return {};
}

void MillLiner::refresh_aggregates() {
    h_max_ = 0;
    wall_free_radius_ = R_;
    env_s_lo_ = 1e300;
    env_s_hi_ = -1e300;
    for (const Kind& kd : kinds_) {
        if (kd.facets.empty()) continue; // not built yet (the constructor builds kind by kind)
        h_max_ = std::max(h_max_, kd.h_max);
        wall_free_radius_ = std::min(wall_free_radius_, kd.wall_free_radius);
        env_s_lo_ = std::min(env_s_lo_, kd.bin_s0);
        env_s_hi_ = std::max(env_s_hi_, kd.bin_s0 + kd.bin_ds * kd.bins_s);
    }
    facets_per_lifter_ = kinds_[0].reference.n_triangles();
}

void MillLiner::add_static_mesh(geometry::SurfaceMesh mesh, TypeId material) {
    revision_ = next_revision();
    for (int t = 0; t < mesh.n_triangles(); ++t)
        static_facets_.push_back({-1, -1, -1, mesh.area(t)});
    statics_.add_mesh(std::move(mesh), material);
}

std::vector<int> MillLiner::lifters_of_kind(int kind) const {
    std::vector<int> out;
    for (int k = 0; k < cfg_.n_lifters; ++k)
        if (kind_of(k) == kind) out.push_back(k);
    return out;
}

void MillLiner::set_heights(int kind, std::span<const Real> heights) {
    if (cfg_.n_lifters == 0) throw std::invalid_argument("MillLiner::set_heights: no lifters");
    if (kind < 0 || kind >= n_kinds())
        throw std::invalid_argument(fmt::format("MillLiner::set_heights: no lifter kind {}", kind));
    Kind& kd = kinds_[static_cast<std::size_t>(kind)];
    const Kind previous = kd;
    LifterGrid& g = kd.grid;
    g.set_heights(heights);
    std::string problem;
    for (int i = 0; i <= g.n() && problem.empty(); ++i) {
        for (int j = 0; j <= g.m() && problem.empty(); ++j) {
            const Real h = g.h[g.index(i, j)];
            const bool flank_node = (i == 0 && leading_flank_) || (i == g.n() && trailing_flank_);
            if (!(h < R_ - cfg_.clearance)) {
                problem =
                    fmt::format("node ({}, {}) height {:.6g} m reaches R - clearance", i, j, h);
            } else if (flank_node && h < 0) {
                problem = fmt::format("flank node ({}, {}) below the shell", i, j);
            } else if (i > 0 && !(g.s[g.index(i, j)] > g.s[g.index(i - 1, j)])) {
                problem = fmt::format("nodes {} and {} crossed at z node {}", i - 1, i, j);
            }
        }
    }
    if (problem.empty()) problem = build(kind);
    if (!problem.empty()) {
        kd = previous;
        revision_ = next_revision();
        refresh_aggregates();
        throw RunFailure("worn lifter mesh is invalid, cannot continue: " + problem);
    }
}

void MillLiner::update_lifter_angles(Real rotation) const {
    const int N = cfg_.n_lifters;
    const Real delta = pitch_angle();
    lifter_cs_.resize(4 * static_cast<std::size_t>(N));
    for (int k = 0; k < N; ++k) {
        const Real rot = rotation + k * delta;
        Real* cs = lifter_cs_.data() + 4 * k;
        cs[0] = std::cos(-rot);
        cs[1] = std::sin(-rot);
        cs[2] = std::cos(rot);
        cs[3] = std::sin(rot);
    }
    lifter_cs_rotation_ = rotation;
}

bool MillLiner::lifter_reachable(const Vec3& centre, Real radius, Real reach, Real rotation,
                                 Real window) const {
    if (cfg_.n_lifters == 0) return false;
    const Real rho = std::sqrt(centre.x() * centre.x() + centre.y() * centre.y());
    const Real rho_min = rho - reach;
    if (!(rho_min > radius + reach)) return true; // near the axis: every direction
    // lifter_contacts() takes lifters k with k delta in [b + s_lo/R - m, b + s_hi/R + m], b the
    // ball's angle from approx_atan2 and m = t(r / rho) (1 + 1e-9) + 1e-12 + atan2_error with
    // t(u) = u / sqrt(1 - u^2) >= asin(u). Within `reach` the ball's true angle moves by at most
    // asin(reach / rho) <= t(reach / rho) and its rho stays >= rho_min; the rotation moves b by
    // at most `window`; two more atan2_error cover this lookup's own approx_atan2. The interval
    // below contains every such interval (and is not empty where any of them is not).
    const auto t = [](Real u) { return u / std::sqrt(1 - u * u); };
    const Real m = (t(reach / rho) + t(radius / rho_min)) * (1 + 1e-9) + 1e-12 + 3 * atan2_error +
                   std::abs(window) + 1e-9;
    if (!(m < pi)) return true;
    const Real delta = pitch_angle();
    const Real s_lo = env_s_lo_, s_hi = env_s_hi_;
    const Real b = wrap(approx_atan2(-centre.x(), centre.y()) - rotation - theta0_, 0, 2 * pi);
    return std::floor((b + s_hi / R_ + m) / delta) >= std::ceil((b + s_lo / R_ - m) / delta);
}

template <class F>
void MillLiner::visit_lifter_candidates(const Vec3& centre, Real radius, Real rotation,
                                        F&& on_lifter) const {
    const int N = cfg_.n_lifters;
    const Real delta = pitch_angle();
    if (!(rotation == lifter_cs_rotation_)) update_lifter_angles(rotation);
    // The lookup below only selects candidate lifters and bins; the contacts come from the
    // exact geometry of the candidates (geometry::surface_contacts, which a superset of candidates
    // does not change). So cheap bounds serve here: rho to within an ulp, the half angle the ball
    // subtends bounded above by tan(asin(r/rho)) = (r/rho) / sqrt(1 - (r/rho)^2) >= asin(r/rho),
    // and the ball's angle from approx_atan2(), off by at most atan2_error (the margin m_ang
    // covers both the ulps and that error).
    const Real rho = std::sqrt(centre.x() * centre.x() + centre.y() * centre.y());
    const bool everywhere = rho <= radius;
    const Real ratio = radius / rho;
    const Real m_ang =
        everywhere
            ? pi
            : std::min(pi, ratio / std::sqrt(1 - ratio * ratio)) * (1 + 1e-9) + 1e-12 + atan2_error;
    const Real s_lo = env_s_lo_, s_hi = env_s_hi_; // every kind's lifters lie within
    // Ball angle ahead of lifter 0's leading edge; lifter k spans [k delta - s_hi/R, k delta -
    // s_lo/R].
    const Real b = wrap(approx_atan2(-centre.x(), centre.y()) - rotation - theta0_, 0, 2 * pi);
    int k_lo = static_cast<int>(std::ceil((b + s_lo / R_ - m_ang) / delta));
    int k_hi = static_cast<int>(std::floor((b + s_hi / R_ + m_ang) / delta));
    if (k_hi - k_lo + 1 >= N) {
        k_lo = 0;
        k_hi = N - 1;
    }
    constexpr std::size_t inline_capacity = 256;
    std::array<int, inline_capacity> inline_cand;
    std::vector<int> heap_cand;
    auto process = [&](int k) {
        const Real* cs = lifter_cs_.data() + 4 * k; // cos, sin of -rot and rot
        const Kind& kd = kinds_[static_cast<std::size_t>(kind_of_[static_cast<std::size_t>(k)])];
        const Vec3 c = rotate_cs(centre, cs[0], cs[1]);
        const Real s_mid = 0.5 * (s_lo + s_hi);
        // s of the ball relative to lifter k: (theta_k - theta_ball) R = (k delta - b) R.
        const Real s_ball = wrap((k * delta - b) * R_, s_mid - pi * R_, 2 * pi * R_);
        const Real ms = m_ang * R_;
        const Real ks_lo = kd.bin_s0, ks_hi = kd.bin_s0 + kd.bin_ds * kd.bins_s; // this kind's span
        if (!everywhere && (s_ball + ms < ks_lo || s_ball - ms > ks_hi)) return;
        if (c.z() + radius < 0 || c.z() - radius > L_) return;
        const int bs0 =
            everywhere ? 0
                       : std::clamp(static_cast<int>(std::floor((s_ball - ms - ks_lo) / kd.bin_ds)),
                                    0, kd.bins_s - 1);
        const int bs1 =
            everywhere ? kd.bins_s - 1
                       : std::clamp(static_cast<int>(std::floor((s_ball + ms - ks_lo) / kd.bin_ds)),
                                    0, kd.bins_s - 1);
        const int bz0 = std::clamp(static_cast<int>(std::floor((c.z() - radius) / kd.bin_dz)), 0,
                                   kd.bins_z - 1);
        const int bz1 = std::clamp(static_cast<int>(std::floor((c.z() + radius) / kd.bin_dz)), 0,
                                   kd.bins_z - 1);
        std::size_t n_cand = 0;
        heap_cand.clear();
        for (int bs = bs0; bs <= bs1; ++bs) {
            for (int bz = bz0; bz <= bz1; ++bz) {
                const int bin = bs * kd.bins_z + bz;
                for (int q = kd.bin_start[bin]; q < kd.bin_start[bin + 1]; ++q) {
                    if (n_cand < inline_capacity) {
                        inline_cand[n_cand++] = kd.bin_facets[q];
                    } else {
                        if (heap_cand.empty())
                            heap_cand.assign(inline_cand.begin(), inline_cand.end());
                        heap_cand.push_back(kd.bin_facets[q]);
                    }
                }
            }
        }
        std::span<int> cand = heap_cand.empty() ? std::span<int>(inline_cand.data(), n_cand)
                                                : std::span<int>(heap_cand);
        // The bins' lists are ascending and the bins come in facet order (s, then z), so the
        // candidates are nearly sorted: an insertion sort is linear then (small lists only).
        if (cand.size() <= 64) {
            for (std::size_t u = 1; u < cand.size(); ++u) {
                const int key = cand[u];
                std::size_t w = u;
                for (; w > 0 && cand[w - 1] > key; --w) cand[w] = cand[w - 1];
                cand[w] = key;
            }
        } else {
            std::sort(cand.begin(), cand.end());
        }
        const auto last = std::unique(cand.begin(), cand.end());
        on_lifter(k, c,
                  std::span<const int>(cand.data(), static_cast<std::size_t>(last - cand.begin())));
    };
    // Lifters in ascending k (the candidates are consecutive modulo N).
    const int count = k_hi - k_lo + 1;
    const int first = ((k_lo % N) + N) % N;
    if (first + count <= N) {
        for (int k = first; k < first + count; ++k) process(k);
    } else {
        for (int k = 0; k < first + count - N; ++k) process(k);
        for (int k = first; k < N; ++k) process(k);
    }
}

void MillLiner::emit_lifter_contacts(int k, const Vec3& c, Real radius, Real omega,
                                     std::span<const int> candidates, Sink out, void* ctx) const {
    std::array<geometry::SurfaceContact, geometry::max_contacts_per_patch> found;
    const Real* cs = lifter_cs_.data() + 4 * k; // cos, sin of -rot and rot
    const geometry::SurfaceMesh& ref =
        kinds_[static_cast<std::size_t>(kind_of_[static_cast<std::size_t>(k)])].reference;
    const int nc = geometry::surface_contacts(ref, candidates, c, radius, found);
    for (int q = 0; q < nc; ++q) {
        const geometry::SurfaceContact& sc = found[q];
        const Vec3 p = rotate_cs(sc.point, cs[2], cs[3]);
        out(ctx, geometry::WallContact{
                     3 + geometry::max_contacts_per_patch * k * facets_per_lifter() + sc.key,
                     k * facets_per_lifter() + sc.triangle, cfg_.lifter_material,
                     geometry::WallKind::lifter, p, rotate_cs(sc.normal, cs[2], cs[3]), sc.overlap,
                     Vec3(-omega * p.y(), omega * p.x(), 0)});
    }
}

void MillLiner::lifter_contacts(const Vec3& centre, Real radius, Real rotation, Real omega,
                                Sink out, void* ctx) const {
    visit_lifter_candidates(centre, radius, rotation,
                            [&](int k, const Vec3& c, std::span<const int> cand) {
                                emit_lifter_contacts(k, c, radius, omega, cand, out, ctx);
                            });
}

void MillLiner::lifter_candidates(const Vec3& centre, Real radius, Real reach, Real rotation,
                                  Real window, std::vector<int>& runs) const {
    if (cfg_.n_lifters == 0) return;
    // In lifter k's frame a ball within `reach` of `centre`, at a rotation within `window` of
    // `rotation`, is within reach + rho' window of where `centre` is at `rotation` (a turn by w
    // moves a point at rho' by 2 rho' sin(w/2) <= rho' w), rho' = rho + reach. Every triangle it
    // can touch is within radius + that of `centre` there: the lookup for that larger ball, kept
    // to the triangles that near, plus a margin for rounding far above it.
    const Real rho = std::sqrt(centre.x() * centre.x() + centre.y() * centre.y());
    const Real far = (radius + reach + (rho + reach) * std::abs(window)) * (1 + 1e-6) + 1e-9 * R_;
    const Real far2 = far * far;
    visit_lifter_candidates(
        centre, far, rotation, [&](int k, const Vec3& c, std::span<const int> cand) {
            const geometry::SurfaceMesh& ref = reference_lifter(kind_of(k));
            const std::size_t head = runs.size();
            runs.push_back(k);
            runs.push_back(0);
            for (const int t : cand) {
                if (!ref.triangle_box(t).touches(c, far)) continue;
                const auto& tri = ref.triangle(t);
                const geometry::ClosestPoint cp = geometry::closest_point_triangle(
                    c, ref.vertex(tri[0]), ref.vertex(tri[1]), ref.vertex(tri[2]));
                if (!((cp.point - c).squaredNorm() < far2)) continue;
                runs.push_back(t);
            }
            const auto n = static_cast<int>(runs.size() - head - 2);
            if (n == 0)
                runs.resize(head);
            else
                runs[head + 1] = n;
        });
}

void MillLiner::listed_lifter_contacts(const Vec3& centre, Real radius, Real rotation, Real omega,
                                       std::span<const int> runs, Sink out, void* ctx) const {
    if (!(rotation == lifter_cs_rotation_)) update_lifter_angles(rotation);
    for (std::size_t q = 0; q < runs.size();) {
        const int k = runs[q];
        const auto n = static_cast<std::size_t>(runs[q + 1]);
        const Real* cs = lifter_cs_.data() + 4 * k;
        emit_lifter_contacts(k, rotate_cs(centre, cs[0], cs[1]), radius, omega,
                             runs.subspan(q + 2, n), out, ctx);
        q += 2 + n;
    }
}

geometry::SurfaceMesh MillLiner::lifter_mesh(int k, Real rotation) const {
    const geometry::SurfaceMesh& ref = reference_lifter(kind_of(k));
    std::vector<Real> v(ref.vertices().size());
    const Real a = rotation + k * pitch_angle();
    for (int q = 0; q < ref.n_vertices(); ++q) {
        const Vec3 p = rotate_z(ref.vertex(q), a);
        v[3 * q] = p.x();
        v[3 * q + 1] = p.y();
        v[3 * q + 2] = p.z();
    }
    return geometry::SurfaceMesh(std::move(v), ref.triangles(), ref.smooth_fold());
}

geometry::SurfaceMesh MillLiner::lifters_mesh(Real rotation) const {
    std::vector<Real> v;
    std::vector<geometry::Triangle> t;
    int base = 0; // vertices of the lifters before k
    for (int k = 0; k < cfg_.n_lifters; ++k) {
        const geometry::SurfaceMesh one = lifter_mesh(k, rotation);
        v.insert(v.end(), one.vertices().begin(), one.vertices().end());
        for (auto tri : one.triangles()) {
            for (int& q : tri) q += base;
            t.push_back(tri);
        }
        base += one.n_vertices();
    }
    return geometry::SurfaceMesh(std::move(v), std::move(t), reference_lifter().smooth_fold());
}

} // namespace mw::liner
