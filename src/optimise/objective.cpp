// S^2 of Kalala (2008) (4.15)-(4.18) with analytic gradients; see objective.hpp and docs/wear.md.
#include "millwear/optimise/objective.hpp"

#include "millwear/core/error.hpp"
#include "millwear/liner/cell_triangles.hpp"

#include <Eigen/Dense>
#include <fmt/format.h>

#include "kernels.hpp"
#include <algorithm>
#include <cmath>
#include <limits>

namespace mw::optimise {

namespace {

void require(bool ok, const std::string& file, const std::string& key, const std::string& why) {
    if (!ok) throw InputError(file, key, why);
}

void check_increasing(std::span<const Real> x, const std::string& file, const std::string& key) {
    for (std::size_t i = 0; i < x.size(); ++i) {
        require(std::isfinite(x[i]), file, key, fmt::format("entry {} is not finite", i));
        if (i > 0)
            require(x[i] > x[i - 1], file, key,
                    fmt::format("must be strictly increasing, entry {} = {} <= entry {} = {}", i,
                                x[i], i - 1, x[i - 1]));
    }
}

void check_finite(std::span<const Real> x, const std::string& file, const std::string& key) {
    for (std::size_t i = 0; i < x.size(); ++i)
        require(std::isfinite(x[i]), file, key, fmt::format("entry {} is not finite", i));
}

void check_weights(const Weights& w, const std::string& file) {
    auto nonneg = [&](Real v, const char* key) {
        require(std::isfinite(v) && v >= 0, file, key,
                fmt::format("must be finite and >= 0, got {}", v));
    };
    nonneg(w.lambda, "wear.objective.lambda");
    nonneg(w.alpha, "wear.objective.alpha");
    nonneg(w.beta, "wear.objective.beta");
    nonneg(w.delta, "wear.objective.delta");
    require(std::isfinite(w.axial_smoothing) && w.axial_smoothing >= 0 && w.axial_smoothing <= 1000,
            file, "wear.objective.axial_smoothing",
            fmt::format("must be in [0, 1000], got {}", w.axial_smoothing));
    nonneg(w.gamma, "wear.objective.gamma");
    nonneg(w.coplanarity_weight, "wear.objective.coplanarity_weight");
    require(std::isfinite(w.length_unit) && w.length_unit > 0, file, "wear.objective.length_unit",
            fmt::format("must be > 0 (m), got {}", w.length_unit));
}

} // namespace

namespace {
/// A per-node floor is empty or one value per node, each a number (-infinity allowed).
void check_floor(const std::vector<Real>& f, std::size_t nodes, const std::string& source) {
    require(f.empty() || f.size() == nodes, source, "y_floor",
            fmt::format("needs 0 or one floor per node ({}), got {}", nodes, f.size()));
    for (std::size_t k = 0; k < f.size(); ++k)
        require(!std::isnan(f[k]) && f[k] < std::numeric_limits<Real>::infinity(), source,
                "y_floor", fmt::format("node {} has floor {}: must be a number < +inf", k, f[k]));
}
} // namespace

void validate(const Profile2D& p, std::span<const Real> V, const std::string& source) {
    require(p.s.size() >= 2, source, "s", fmt::format("needs >= 2 nodes, got {}", p.s.size()));
    require(p.y.size() == p.s.size(), source, "y",
            fmt::format("needs one height per node ({}), got {}", p.s.size(), p.y.size()));
    check_increasing(p.s, source, "s");
    check_finite(p.y, source, "y");
    require(std::isfinite(p.length_L) && p.length_L > 0, source, "length_L",
            fmt::format("must be > 0 (m), got {}", p.length_L));
    require(V.size() + 1 == p.s.size(), source, "V",
            fmt::format("needs one volume per cell ({}), got {}", p.s.size() - 1, V.size()));
    check_finite(V, source, "V");
    check_floor(p.y_floor, p.y.size(), source);
    if (p.disc == Discretisation::radial) {
        for (std::size_t i = 0; i < p.y.size(); ++i)
            require(std::abs(p.y[i] - p.pivot_h) > 1e-9, source, "pivot_h",
                    fmt::format("must differ from every node height; node {} has y = {} = pivot", i,
                                p.y[i]));
    }
}

void validate(const Grid3D& g, std::span<const Real> V, const std::string& source) {
    require(g.s_nodes.size() >= 2, source, "s_nodes",
            fmt::format("needs >= 2 nodes, got {}", g.s_nodes.size()));
    require(g.z_nodes.size() >= 2, source, "z_nodes",
            fmt::format("needs >= 2 nodes, got {}", g.z_nodes.size()));
    check_increasing(g.s_nodes, source, "s_nodes");
    check_increasing(g.z_nodes, source, "z_nodes");
    const std::size_t nn = g.s_nodes.size() * g.z_nodes.size();
    require(g.y.size() == nn, source, "y",
            fmt::format("needs (n+1)(m+1) = {} heights, got {}", nn, g.y.size()));
    check_finite(g.y, source, "y");
    const std::size_t nc = (g.s_nodes.size() - 1) * (g.z_nodes.size() - 1);
    require(V.size() == nc, source, "V",
            fmt::format("needs n m = {} cell volumes, got {}", nc, V.size()));
    check_finite(V, source, "V");
    check_floor(g.y_floor, nn, source);
    if (g.disc == Discretisation::radial) {
        require(g.s.empty() || g.s.size() == nn, source, "s",
                fmt::format("needs 0 or one s per node ({}), got {}", nn, g.s.size()));
        check_finite(g.s, source, "s");
        for (std::size_t q = 0; q < nn; ++q)
            require(std::abs(g.y[q] - g.pivot_h) > 1e-9, source, "pivot_h",
                    fmt::format("must differ from every node height; node {} has y = {} = pivot", q,
                                g.y[q]));
    }
}

namespace detail {

namespace {
/// exp(a) for a <= 50, continued by its second-order Taylor polynomial beyond (C^2, finite), so
/// that trial steps of the line search far above y cannot overflow; value and derivative.
Real guarded_exp(Real a, Real& da) {
    constexpr Real a0 = 50;
    if (a <= a0) return da = std::exp(a);
    const Real e0 = std::exp(a0), t = a - a0;
    da = e0 * (1 + t);
    return e0 * (1 + t + 0.5 * t * t);
}
} // namespace

Problem2D make_problem(const Profile2D& p, std::span<const Real> V, const Weights& w) {
    check_weights(w, "objective");
    const Real u = w.length_unit;
    Problem2D P;
    P.n = static_cast<int>(p.s.size()) - 1;
    P.w = w;
    P.w.beta = w.beta; // already per length_unit
    P.L = p.length_L / u;
    P.radial = p.disc == Discretisation::radial;
    P.xo = p.pivot_s / u;
    P.yo = p.pivot_h / u;
    for (std::size_t i = 0; i < p.s.size(); ++i) {
        P.s.push_back(p.s[i] / u);
        P.y0.push_back(p.y[i] / u);
        P.k.push_back(P.radial ? (P.xo - P.s[i]) / (P.yo - P.y0[i]) : 0.0);
    }
    for (Real v : V) P.V.push_back(v / (u * u * u));
    if (P.radial) {
        for (int i = 0; i < P.n; ++i) P.gap_min.push_back(kGapFraction * (P.s[i + 1] - P.s[i]));
        P.order_mult.assign(static_cast<std::size_t>(P.n), 0.0);
        // Orientation sign: the initial profile's total signed pivot-triangle area is positive.
        Real a = 0;
        for (int i = 0; i < P.n; ++i)
            a += 0.5 * (P.y0[i] - P.yo) * (P.y0[i + 1] - P.yo) * (P.k[i] - P.k[i + 1]);
        P.sigma = a >= 0 ? 1.0 : -1.0;
    }
    return P;
}

namespace {
/// Signed pivot-triangle area A_i(x) = sigma/2 (x_i - y_o)(x_i+1 - y_o)(k_i - k_i+1), which is
/// 1/2 det[[1,1,1],[x_o,X_i,X_i+1],[y_o,y_i,y_i+1]] once X_i = x_o + (y_i - y_o) k_i is inserted.
Real pivot_area(const Problem2D& P, int i, Real a, Real b) {
    return P.sigma * 0.5 * (a - P.yo) * (b - P.yo) * (P.k[i] - P.k[i + 1]);
}
} // namespace

Real removed_area_2d(const Problem2D& P, int i, const Real* x) {
    if (P.radial) return pivot_area(P, i, P.y0[i], P.y0[i + 1]) - pivot_area(P, i, x[i], x[i + 1]);
    return 0.5 * ((P.y0[i] - x[i]) + (P.y0[i + 1] - x[i + 1])) * (P.s[i + 1] - P.s[i]);
}

Real eval_2d(const Problem2D& P, const Real* x, Real* g, Terms* t) {
    const int n = P.n;
    const Weights& w = P.w;
    Terms T;
    if (g) std::fill(g, g + n + 1, 0.0);
    // Volume term: sum_i (removed_area_i L - V_i)^2.
    for (int i = 0; i < n; ++i) {
        const Real vp = removed_area_2d(P, i, x) * P.L, r = vp - P.V[i];
        T.volume += r * r;
        T.conserve += P.vol_mult * vp;
        if (g) {
            Real da, db; // d(removed area)/dx_i, /dx_i+1
            if (P.radial) {
                const Real c = -P.sigma * 0.5 * (P.k[i] - P.k[i + 1]);
                da = c * (x[i + 1] - P.yo);
                db = c * (x[i] - P.yo);
            } else {
                da = db = -0.5 * (P.s[i + 1] - P.s[i]);
            }
            g[i] += (2 * r + P.vol_mult) * P.L * da;
            g[i + 1] += (2 * r + P.vol_mult) * P.L * db;
        }
    }
    // Slopes q_i = (x_i+1 - x_i) / (X_i+1 - X_i) with moved X (radial) and their derivatives.
    std::vector<Real> q(n), dqa(n), dqb(n);
    for (int i = 0; i < n; ++i) {
        const Real D = P.X(i + 1, x[i + 1]) - P.X(i, x[i]);
        q[i] = (x[i + 1] - x[i]) / D;
        dqb[i] = (1 - q[i] * P.k[i + 1]) / D; // dq_i / dx_i+1
        dqa[i] = -(1 - q[i] * P.k[i]) / D;    // dq_i / dx_i
    }
    if (w.lambda > 0) {
        for (int i = 0; i + 1 < n; ++i) {
            const Real e = q[i + 1] - q[i];
            T.lambda += w.lambda * e * e;
            if (g) {
                const Real c = 2 * w.lambda * e;
                g[i + 1] += c * dqa[i + 1];
                g[i + 2] += c * dqb[i + 1];
                g[i] -= c * dqa[i];
                g[i + 1] -= c * dqb[i];
            }
        }
    }
    if (w.alpha > 0) {
        for (int i = 0; i < n; ++i) {
            const Real q0 = (P.y0[i + 1] - P.y0[i]) / (P.s[i + 1] - P.s[i]);
            const Real e = q0 - q[i];
            T.alpha += w.alpha * e * e;
            if (g) {
                const Real c = -2 * w.alpha * e;
                g[i] += c * dqa[i];
                g[i + 1] += c * dqb[i];
            }
        }
    }
    if (w.negative_wear == NegativeWear::penalty) {
        for (int i = 0; i <= n; ++i) {
            Real de = 0;
            T.beta += guarded_exp(w.beta * (x[i] - P.y0[i]), de);
            if (g) g[i] += w.beta * de;
        }
    }
    if (P.radial && P.rho > 0) { // node order, augmented Lagrangian (kernels.hpp)
        for (int i = 0; i < n; ++i) {
            const Real gi = P.gap_min[i] - (P.X(i + 1, x[i + 1]) - P.X(i, x[i]));
            const Real mu = P.order_mult[i], tt = mu + P.rho * gi;
            if (tt > 0) {
                T.ordering += (tt * tt - mu * mu) / (2 * P.rho);
                if (g) {
                    g[i + 1] -= tt * P.k[i + 1];
                    g[i] += tt * P.k[i];
                }
            } else {
                T.ordering -= mu * mu / (2 * P.rho);
            }
        }
    }
    if (t) *t = T;
    return T.total();
}

Real update_order_2d(Problem2D& P, const Real* x) {
    if (!P.radial) return 0;
    Real res = 0;
    for (int i = 0; i < P.n; ++i) {
        const Real gi = P.gap_min[i] - (P.X(i + 1, x[i + 1]) - P.X(i, x[i]));
        Real& mu = P.order_mult[i];
        res = std::max(res, std::abs(std::max(gi, -mu / P.rho)));
        mu = std::max(0.0, mu + P.rho * gi);
    }
    return res;
}

Problem3D make_problem(const Grid3D& gr, std::span<const Real> V, const Weights& w) {
    check_weights(w, "objective");
    const Real u = w.length_unit;
    Problem3D P;
    P.n = static_cast<int>(gr.s_nodes.size()) - 1;
    P.m = static_cast<int>(gr.z_nodes.size()) - 1;
    P.w = w;
    for (Real s : gr.s_nodes) P.s.push_back(s / u);
    for (Real z : gr.z_nodes) P.z.push_back(z / u);
    // The grid-relative axial smoothing (Weights::axial_smoothing): delta + kappa ds^2 dz^4 with
    // the mean cell sides; a slice (m < 2) has no axial slope change term, its weights stay.
    if (P.m >= 2 && w.axial_smoothing > 0) {
        const Real ds = (P.s.back() - P.s.front()) / P.n;
        const Real dz = (P.z.back() - P.z.front()) / P.m;
        P.w.delta = w.delta + w.axial_smoothing * ds * ds * dz * dz * dz * dz;
    }
    P.y0.resize(gr.y.size());
    P.S.resize(gr.y.size());
    P.k.assign(gr.y.size(), 0.0);
    P.radial = gr.disc == Discretisation::radial;
    for (int i = 0; i <= P.n; ++i)
        for (int j = 0; j <= P.m; ++j) {
            const auto q = static_cast<std::size_t>(i * (P.m + 1) + j);
            const int c = P.col(i, j);
            P.y0[c] = gr.y[q] / u;
            P.S[c] = (P.radial && !gr.s.empty() ? gr.s[q] : gr.s_nodes[i]) / u;
            if (P.radial) P.k[c] = (gr.pivot_s / u - P.S[c]) / (gr.pivot_h / u - P.y0[c]);
        }
    for (Real v : V) P.V.push_back(v / (u * u * u));
    if (P.radial) {
        for (int j = 0; j <= P.m; ++j)
            for (int i = 0; i < P.n; ++i)
                P.gap_min.push_back(kGapFraction * (P.S[P.col(i + 1, j)] - P.S[P.col(i, j)]));
        P.order_mult.assign(P.gap_min.size(), 0.0);
    }
    return P;
}

namespace {
/// Adds the gradient of the signed tetrahedron volume (b - a) . ((c - a) x (d - a)) / 6 by its
/// four vertices, times `f`, into ga..gd.
void tetra_gradient(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d, Real f, Vec3& ga,
                    Vec3& gb, Vec3& gc, Vec3& gd) {
    const Vec3 B = b - a, C = c - a, D = d - a;
    const Vec3 db = C.cross(D) * (f / 6), dc = D.cross(B) * (f / 6), dd = B.cross(C) * (f / 6);
    gb += db;
    gc += dc;
    gd += dd;
    ga -= db + dc + dd;
}
} // namespace

Real removed_volume_3d(const Problem3D& P, int i, int j, int jw0, const Real* xw,
                       std::array<Real, 4>* dv) {
    const int n1 = P.n + 1;
    const int ii[4] = {i, i + 1, i + 1, i};
    const int jj[4] = {j, j, j + 1, j + 1};
    std::array<Vec3, 4> o, nw;
    for (int k = 0; k < 4; ++k) {
        const Real yn = xw[(jj[k] - jw0) * n1 + ii[k]];
        o[k] = Vec3(P.S[P.col(ii[k], jj[k])], P.y0[P.col(ii[k], jj[k])], P.z[jj[k]]);
        nw[k] = Vec3(P.X(ii[k], jj[k], yn), yn, P.z[jj[k]]);
    }
    if (dv) {
        if (!P.radial) {
            // dV'/dy'_k = -dx dz / 6 times the number of the cell's triangles at corner k
            // (liner::cell_triangles: 1, 2, 1, 2 for the diagonal 1-3)
            const Real c = -(P.s[i + 1] - P.s[i]) * (P.z[j + 1] - P.z[j]) / 6;
            *dv = {0, 0, 0, 0};
            for (const auto& t : liner::cell_triangles)
                for (const int k : t) (*dv)[static_cast<std::size_t>(k)] += c;
        } else { // the six tetrahedra of cell_volume_3d, differentiated by the moved corners
            std::array<Vec3, 4> go{}, gn{};
            for (auto& v : go) v.setZero();
            for (auto& v : gn) v.setZero();
            for (const auto& t : liner::cell_triangles) {
                const int a = t[0], b = t[1], c = t[2];
                tetra_gradient(o[a], o[b], o[c], nw[a], 1, go[a], go[b], go[c], gn[a]);
                tetra_gradient(o[b], o[c], nw[a], nw[b], 1, go[b], go[c], gn[a], gn[b]);
                tetra_gradient(o[c], nw[a], nw[b], nw[c], 1, go[c], gn[a], gn[b], gn[c]);
            }
            for (int k = 0; k < 4; ++k) (*dv)[k] = gn[k].x() * P.k[P.col(ii[k], jj[k])] + gn[k].y();
        }
    }
    return cell_volume_3d(o, nw);
}

Real update_order_3d(Problem3D& P, const Real* x) {
    if (!P.radial) return 0;
    Real res = 0;
    for (int j = 0; j <= P.m; ++j)
        for (int i = 0; i < P.n; ++i) {
            const auto o = static_cast<std::size_t>(j * P.n + i);
            const Real gi =
                P.gap_min[o] - (P.X(i + 1, j, x[P.col(i + 1, j)]) - P.X(i, j, x[P.col(i, j)]));
            Real& mu = P.order_mult[o];
            res = std::max(res, std::abs(std::max(gi, -mu / P.rho)));
            mu = std::max(0.0, mu + P.rho * gi);
        }
    return res;
}

Real coplanarity_3d(const Problem3D& P, int i, int j, int jw0, const Real* xw,
                    std::array<Real, 4>* dc) {
    const int n1 = P.n + 1;
    const int ii[4] = {i, i + 1, i + 1, i};
    const int jj[4] = {j, j, j + 1, j + 1};
    Real y[4];
    for (int k = 0; k < 4; ++k) y[k] = xw[(jj[k] - jw0) * n1 + ii[k]];
    if (!P.radial) {
        if (dc) *dc = {1, -1, 1, -1};
        return y[0] - y[1] + y[2] - y[3];
    }
    // (P1 - P0) . ((P2 - P0) x (P3 - P0)) / (dx dz): 6 x the signed tetrahedron (P0, P1, P2, P3).
    std::array<Vec3, 4> p;
    for (int k = 0; k < 4; ++k) p[k] = Vec3(P.X(ii[k], jj[k], y[k]), y[k], P.z[jj[k]]);
    const Real scale = 6 / ((P.s[i + 1] - P.s[i]) * (P.z[j + 1] - P.z[j]));
    if (dc) {
        std::array<Vec3, 4> g;
        for (auto& v : g) v.setZero();
        tetra_gradient(p[0], p[1], p[2], p[3], scale, g[0], g[1], g[2], g[3]);
        for (int k = 0; k < 4; ++k) (*dc)[k] = g[k].x() * P.k[P.col(ii[k], jj[k])] + g[k].y();
    }
    return tetra_volume(p[0], p[1], p[2], p[3]) * scale;
}

Real eval_3d(const Problem3D& P, int j_begin, int j_end, int jw0, const Real* xw, Real* gw,
             Terms* t) {
    const int n = P.n, m = P.m, n1 = n + 1;
    const Weights& w = P.w;
    Terms T;
    auto at = [&](int i, int j) { return (j - jw0) * n1 + i; };
    auto X = [&](int i, int j) { return xw[at(i, j)]; };
    auto Y0 = [&](int i, int j) { return P.y0[P.col(i, j)]; };
    auto G = [&](int i, int j, Real v) {
        if (gw) gw[at(i, j)] += v;
    };
    // Cells: volume term and coplanarity penalty (anchor = cell column j < m).
    const int cj1 = std::min(j_end, m);
    for (int j = j_begin; j < cj1; ++j) {
        for (int i = 0; i < n; ++i) {
            // corners (i,j), (i+1,j), (i+1,j+1), (i,j+1) and the derivatives by their heights
            auto G4 = [&](const std::array<Real, 4>& d, Real f) {
                G(i, j, f * d[0]);
                G(i + 1, j, f * d[1]);
                G(i + 1, j + 1, f * d[2]);
                G(i, j + 1, f * d[3]);
            };
            std::array<Real, 4> dv{}, dc{};
            const Real vp = removed_volume_3d(P, i, j, jw0, xw, gw ? &dv : nullptr);
            const Real r = vp - P.V[i * m + j];
            T.volume += r * r;
            T.conserve += P.vol_mult * vp;
            if (gw) G4(dv, 2 * r + P.vol_mult);
            if (w.coplanarity == Coplanarity::penalty) {
                const Real cp = coplanarity_3d(P, i, j, jw0, xw, gw ? &dc : nullptr);
                T.coplanarity += w.coplanarity_weight * cp * cp;
                if (gw) G4(dc, 2 * w.coplanarity_weight * cp);
            } else if (w.coplanarity == Coplanarity::enforce && P.rho > 0) {
                const Real cp = coplanarity_3d(P, i, j, jw0, xw, gw ? &dc : nullptr);
                const Real mu = P.mult[i * m + j];
                T.coplanarity += mu * cp + 0.5 * P.rho * cp * cp;
                if (gw) G4(dc, mu + P.rho * cp);
            }
        }
    }
    // Per node column j: circumferential slope change (lambda), slope vs initial (alpha), beta.
    const int nj1 = std::min(j_end, m + 1);
    for (int j = j_begin; j < nj1 && P.radial; ++j) {
        // Radial: slopes q_i = (y'_i+1 - y'_i) / (X'_i+1 - X'_i) with the moved X (as 2D radial).
        std::vector<Real> q(n), dqa(n), dqb(n);
        for (int i = 0; i < n; ++i) {
            const Real D = P.X(i + 1, j, X(i + 1, j)) - P.X(i, j, X(i, j));
            q[i] = (X(i + 1, j) - X(i, j)) / D;
            dqb[i] = (1 - q[i] * P.k[P.col(i + 1, j)]) / D; // dq_i / dy'_i+1
            dqa[i] = -(1 - q[i] * P.k[P.col(i, j)]) / D;    // dq_i / dy'_i
        }
        for (int i = 0; i + 1 < n && w.lambda > 0; ++i) {
            const Real e = q[i + 1] - q[i];
            T.lambda += w.lambda * e * e;
            const Real c = 2 * w.lambda * e;
            G(i + 1, j, c * dqa[i + 1] - c * dqb[i]);
            G(i + 2, j, c * dqb[i + 1]);
            G(i, j, -c * dqa[i]);
        }
        for (int i = 0; i < n && w.alpha > 0; ++i) {
            const Real q0 = (Y0(i + 1, j) - Y0(i, j)) / (P.S[P.col(i + 1, j)] - P.S[P.col(i, j)]);
            const Real e = q0 - q[i];
            T.alpha += w.alpha * e * e;
            const Real c = -2 * w.alpha * e;
            G(i, j, c * dqa[i]);
            G(i + 1, j, c * dqb[i]);
        }
        for (int i = 0; i < n && P.rho > 0; ++i) { // node order, augmented Lagrangian
            const auto o = static_cast<std::size_t>(j * n + i);
            const Real gi = P.gap_min[o] - (P.X(i + 1, j, X(i + 1, j)) - P.X(i, j, X(i, j)));
            const Real mu = P.order_mult[o], tt = mu + P.rho * gi;
            if (tt > 0) {
                T.ordering += (tt * tt - mu * mu) / (2 * P.rho);
                G(i + 1, j, -tt * P.k[P.col(i + 1, j)]);
                G(i, j, tt * P.k[P.col(i, j)]);
            } else {
                T.ordering -= mu * mu / (2 * P.rho);
            }
        }
    }
    for (int j = j_begin; j < nj1; ++j) {
        for (int i = 0; i + 1 < n && w.lambda > 0 && !P.radial; ++i) {
            const Real d0 = P.s[i + 1] - P.s[i], d1 = P.s[i + 2] - P.s[i + 1];
            const Real e = (X(i + 2, j) - X(i + 1, j)) / d1 - (X(i + 1, j) - X(i, j)) / d0;
            T.lambda += w.lambda * e * e;
            const Real c = 2 * w.lambda * e;
            G(i + 2, j, c / d1);
            G(i + 1, j, -c / d1 - c / d0);
            G(i, j, c / d0);
        }
        for (int i = 0; i < n && w.alpha > 0 && !P.radial; ++i) {
            const Real d = P.s[i + 1] - P.s[i];
            const Real e = ((Y0(i + 1, j) - Y0(i, j)) - (X(i + 1, j) - X(i, j))) / d;
            T.alpha += w.alpha * e * e;
            const Real c = 2 * w.alpha * e / d;
            G(i + 1, j, -c);
            G(i, j, c);
        }
        if (w.negative_wear == NegativeWear::penalty) {
            for (int i = 0; i <= n; ++i) {
                Real de = 0;
                T.beta += guarded_exp(w.beta * (X(i, j) - Y0(i, j)), de);
                G(i, j, w.beta * de);
            }
        }
    }
    // Axial: slope change (delta, anchor j <= m-2) and slope vs initial (gamma, anchor j <= m-1).
    for (int j = j_begin; j < std::min(j_end, m - 1) && w.delta > 0; ++j) {
        const Real d0 = P.z[j + 1] - P.z[j], d1 = P.z[j + 2] - P.z[j + 1];
        for (int i = 0; i <= n; ++i) {
            const Real e = (X(i, j + 2) - X(i, j + 1)) / d1 - (X(i, j + 1) - X(i, j)) / d0;
            T.delta += w.delta * e * e;
            const Real c = 2 * w.delta * e;
            G(i, j + 2, c / d1);
            G(i, j + 1, -c / d1 - c / d0);
            G(i, j, c / d0);
        }
    }
    for (int j = j_begin; j < cj1 && w.gamma > 0; ++j) {
        const Real d = P.z[j + 1] - P.z[j];
        for (int i = 0; i <= n; ++i) {
            const Real e = ((Y0(i, j + 1) - Y0(i, j)) - (X(i, j + 1) - X(i, j))) / d;
            T.gamma += w.gamma * e * e;
            const Real c = 2 * w.gamma * e / d;
            G(i, j + 1, -c);
            G(i, j, c);
        }
    }
    if (t) *t = T;
    return T.total();
}

} // namespace detail

Real objective_2d(const Profile2D& p, std::span<const Real> V, const Weights& w,
                  std::span<const Real> y_new, std::span<Real> grad, Terms* terms) {
    validate(p, V);
    require(y_new.size() == p.s.size(), "objective", "y_new",
            fmt::format("needs {} entries, got {}", p.s.size(), y_new.size()));
    require(grad.empty() || grad.size() == y_new.size(), "objective", "grad",
            fmt::format("needs 0 or {} entries, got {}", y_new.size(), grad.size()));
    const auto P = detail::make_problem(p, V, w);
    std::vector<Real> x(y_new.size());
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = y_new[i] / w.length_unit;
    std::vector<Real> g(grad.empty() ? 0 : x.size());
    const Real f = detail::eval_2d(P, x.data(), g.empty() ? nullptr : g.data(), terms);
    for (std::size_t i = 0; i < g.size(); ++i) grad[i] = g[i] / w.length_unit;
    return f;
}

Real objective_3d(const Grid3D& gr, std::span<const Real> V, const Weights& w,
                  std::span<const Real> y_new, std::span<Real> grad, Terms* terms) {
    validate(gr, V);
    require(y_new.size() == gr.y.size(), "objective", "y_new",
            fmt::format("needs {} entries, got {}", gr.y.size(), y_new.size()));
    require(grad.empty() || grad.size() == y_new.size(), "objective", "grad",
            fmt::format("needs 0 or {} entries, got {}", y_new.size(), grad.size()));
    const auto P = detail::make_problem(gr, V, w);
    const int m1 = P.m + 1;
    std::vector<Real> x(y_new.size()), g(y_new.size(), 0.0);
    for (int i = 0; i <= P.n; ++i)
        for (int j = 0; j < m1; ++j) x[P.col(i, j)] = y_new[i * m1 + j] / w.length_unit;
    const Real f = detail::eval_3d(P, 0, m1, 0, x.data(), grad.empty() ? nullptr : g.data(), terms);
    if (!grad.empty())
        for (int i = 0; i <= P.n; ++i)
            for (int j = 0; j < m1; ++j) grad[i * m1 + j] = g[P.col(i, j)] / w.length_unit;
    return f;
}

std::vector<Real> removed_volumes_2d(const Profile2D& p, std::span<const Real> y_new) {
    std::vector<Real> zeroV(p.s.size() > 0 ? p.s.size() - 1 : 0, 0.0);
    validate(p, zeroV);
    Weights w;
    w.length_unit = 1.0; // SI directly
    const auto P = detail::make_problem(p, zeroV, w);
    std::vector<Real> out(P.n);
    for (int i = 0; i < P.n; ++i) out[i] = detail::removed_area_2d(P, i, y_new.data()) * P.L;
    return out;
}

std::vector<Real> removed_volumes_3d(const Grid3D& gr, std::span<const Real> y_new) {
    const std::size_t nc = (gr.s_nodes.size() - 1) * (gr.z_nodes.size() - 1);
    std::vector<Real> zeroV(nc, 0.0);
    validate(gr, zeroV);
    Weights w;
    w.length_unit = 1.0;
    const auto P = detail::make_problem(gr, zeroV, w);
    const int m1 = P.m + 1;
    std::vector<Real> x(y_new.size());
    for (int i = 0; i <= P.n; ++i)
        for (int j = 0; j < m1; ++j) x[P.col(i, j)] = y_new[i * m1 + j];
    std::vector<Real> out(nc);
    for (int i = 0; i < P.n; ++i)
        for (int j = 0; j < P.m; ++j)
            out[i * P.m + j] = detail::removed_volume_3d(P, i, j, 0, x.data());
    return out;
}

Real tetra_volume(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    return (b - a).dot((c - a).cross(d - a)) / 6.0;
}

Real tetra_volume_cayley_menger(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
    const Vec3 p[4] = {a, b, c, d};
    Eigen::Matrix<Real, 5, 5> M;
    M.setOnes();
    M(0, 0) = 0;
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) M(i + 1, j + 1) = (p[i] - p[j]).squaredNorm();
    const Real v2 = M.determinant() / 288.0;
    return std::sqrt(std::max(v2, 0.0));
}

Real cell_volume_3d(const std::array<Vec3, 4>& o, const std::array<Vec3, 4>& nw) {
    // The prism between old triangle (a,b,c) and new (a',b',c') of each of the cell's two
    // triangles (liner::cell_triangles, the lifter mesh's), as three signed tetrahedra. With
    // points (s, height, z), both triangles run so that (b-a, c-a, a'-a) is right-handed when a'
    // lies below a, hence V' > 0 for removal (checked against CGAL's volume between two meshes).
    Real v = 0;
    for (const auto& t : liner::cell_triangles) {
        const Vec3 &a = o[t[0]], &b = o[t[1]], &c = o[t[2]];
        const Vec3 &a2 = nw[t[0]], &b2 = nw[t[1]], &c2 = nw[t[2]];
        v += tetra_volume(a, b, c, a2) + tetra_volume(b, c, a2, b2) + tetra_volume(c, a2, b2, c2);
    }
    return v;
}

Real max_coplanarity_residual(const Grid3D& g, std::span<const Real> y_new) {
    const std::size_t n = g.s_nodes.size() - 1, m = g.z_nodes.size() - 1, m1 = m + 1;
    Real r = 0;
    if (g.disc != Discretisation::radial) {
        for (std::size_t i = 0; i < n; ++i)
            for (std::size_t j = 0; j < m; ++j)
                r = std::max(r, std::abs(y_new[i * m1 + j] - y_new[(i + 1) * m1 + j] +
                                         y_new[(i + 1) * m1 + j + 1] - y_new[i * m1 + j + 1]));
        return r;
    }
    Weights w;
    w.length_unit = 1.0; // SI directly
    const auto P = detail::make_problem(g, std::vector<Real>(n * m, 0.0), w);
    std::vector<Real> x(y_new.size());
    for (std::size_t i = 0; i <= n; ++i)
        for (std::size_t j = 0; j < m1; ++j)
            x[static_cast<std::size_t>(P.col(static_cast<int>(i), static_cast<int>(j)))] =
                y_new[i * m1 + j];
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = 0; j < m; ++j)
            r = std::max(r, std::abs(detail::coplanarity_3d(P, static_cast<int>(i),
                                                            static_cast<int>(j), 0, x.data())));
    return r;
}

} // namespace mw::optimise
