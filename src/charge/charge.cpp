#include "millwear/charge/charge.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace mw::charge {

namespace {

constexpr const char* kFile = "charge";

/// Every bad input of this module goes through here: InputError("charge", key, why, line).
/// Cold (optimised for size, out of the hot paths); that also keeps GCC 12 -O3 from its false
/// -Wrestrict (GCC bug 105329) on the inlined string concatenation of InputError::compose.
[[noreturn, gnu::cold, gnu::noinline]] void bad(const std::string& key, const std::string& why,
                                                std::int64_t line = 0) {
    throw InputError(std::string(kFile), key, why, line);
}

std::string size_key(std::size_t k, const char* field) {
    return fmt::format("charge.sizes.{}.{}", k, field);
}

Real ball_volume(Real d) {
    return pi * d * d * d / 6.0;
}

void validate(const ChargeRequest& q, const MillSpace& m) {
    if (!(m.radius > 0) || !std::isfinite(m.radius))
        bad("mill.diameter", fmt::format("must be > 0, got {}", 2 * m.radius));
    if (!(m.length > 0) || !std::isfinite(m.length))
        bad("mill.length", fmt::format("must be > 0, got {}", m.length));
    if (!(m.clearance_radius > 0) || m.clearance_radius > m.radius)
        bad("lifters", fmt::format("clearance radius inside the lifter tips must be in (0, R = "
                                   "{}], got {}",
                                   m.radius, m.clearance_radius));
    if (q.sizes.empty()) bad("charge.sizes", "at least one size is needed");
    Real sum = 0;
    for (std::size_t k = 0; k < q.sizes.size(); ++k) {
        const Real d = q.sizes[k].diameter;
        const Real f = q.sizes[k].fraction;
        if (!(d > 0) || !std::isfinite(d))
            bad(size_key(k, "diameter"), fmt::format("must be > 0, got {}", d));
        if (d > m.length || d >= m.clearance_radius)
            bad(size_key(k, "diameter"),
                fmt::format("a ball of {} m does not fit the mill (at most the length "
                            "{} m and below the clearance radius {} m)",
                            d, m.length, m.clearance_radius));
        const char* basis = q.basis == FractionBasis::mass ? "mass" : "number";
        if (!(f > 0) || f > 1)
            bad(size_key(k, "fraction"),
                fmt::format("{} fraction must be in (0, 1], got {}", basis, f));
        sum += f;
    }
    if (!fractions_sum_to_one(sum))
        bad("charge.sizes", fmt::format("{} fractions must sum to 1 (within {}), got {}",
                                        q.basis == FractionBasis::mass ? "mass" : "number",
                                        fraction_sum_tolerance, sum));
    if (q.count < 0) bad("charge.count", fmt::format("must be >= 0, got {}", q.count));
    if (q.count == 0 && (!(q.filling > 0) || q.filling >= 1))
        bad("charge.filling",
            fmt::format("must be in (0, 1) (or give charge.count), got {}", q.filling));
    if (!(q.porosity >= 0) || q.porosity >= 1)
        bad("charge.porosity", fmt::format("must be in [0, 1), got {}", q.porosity));
}

} // namespace

Real shell_filling_for_free_volume(Real j_free, const MillSpace& m, Real lifter_volume) {
    const Real shell = pi * m.radius * m.radius * m.length;
    if (!(lifter_volume >= 0) || !(lifter_volume < shell))
        bad("charge.hold_filling",
            fmt::format("the lifters' volume {} m^3 must be in [0, pi R^2 L = {} m^3)",
                        lifter_volume, shell));
    return j_free * (shell - lifter_volume) / shell;
}

namespace {

/// splitmix64 (Steele, Lea, Flood 2014): a stateless mix for deterministic per-site jitter.
std::uint64_t mix(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ull;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
    return x ^ (x >> 31);
}
/// Uniform in [-1, 1) from a hash.
Real unit(std::uint64_t h) {
    return static_cast<Real>(h >> 11) * 0x1.0p-52 - 1.0;
}

/// Hashed cell grid of ball indices, cell size h.
class Grid {
public:
    explicit Grid(Real h)
        : h_(h) {}
    Real cell() const { return h_; }
    std::int64_t index(Real x) const { return static_cast<std::int64_t>(std::floor(x / h_)); }
    static std::uint64_t key(std::int64_t i, std::int64_t j, std::int64_t k) {
        constexpr std::int64_t off = 1 << 20;
        return (static_cast<std::uint64_t>(i + off) << 42) |
               (static_cast<std::uint64_t>(j + off) << 21) | static_cast<std::uint64_t>(k + off);
    }
    void insert(const Vec3& p, std::int32_t id) {
        cells_[key(index(p.x()), index(p.y()), index(p.z()))].push_back(id);
    }
    const std::vector<std::int32_t>* at(std::int64_t i, std::int64_t j, std::int64_t k) const {
        const auto it = cells_.find(key(i, j, k));
        return it == cells_.end() ? nullptr : &it->second;
    }

private:
    Real h_;
    std::unordered_map<std::uint64_t, std::vector<std::int32_t>> cells_;
};

} // namespace

std::vector<Real> number_fractions(const ChargeRequest& q, const MillSpace& m) {
    validate(q, m);
    std::vector<Real> f;
    Real sum = 0;
    for (const auto& s : q.sizes) {
        // a mass (= solid volume) share over one ball's volume is a share of the ball count
        f.push_back(q.basis == FractionBasis::mass ? s.fraction / ball_volume(s.diameter)
                                                   : s.fraction);
        sum += f.back();
    }
    for (Real& x : f) x /= sum;
    return f;
}

std::vector<std::int64_t> balls_for_filling(const ChargeRequest& q, const MillSpace& m) {
    const std::vector<Real> f = number_fractions(q, m);
    const std::size_t nc = q.sizes.size();
    std::vector<std::int64_t> n(nc, 0);
    std::vector<Real> exact(nc, 0);
    if (q.count > 0) {
        for (std::size_t c = 0; c < nc; ++c) exact[c] = static_cast<Real>(q.count) * f[c];
    } else {
        const Real target = q.filling * pi * m.radius * m.radius * m.length * (1 - q.porosity);
        Real mean = 0;
        for (std::size_t c = 0; c < nc; ++c) mean += f[c] * ball_volume(q.sizes[c].diameter);
        for (std::size_t c = 0; c < nc; ++c) exact[c] = f[c] * target / mean;
    }
    for (std::size_t c = 0; c < nc; ++c) n[c] = static_cast<std::int64_t>(std::floor(exact[c]));
    std::vector<std::size_t> order(nc);
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return exact[a] - std::floor(exact[a]) > exact[b] - std::floor(exact[b]);
    });
    if (q.count > 0) {
        std::int64_t missing = q.count - std::accumulate(n.begin(), n.end(), std::int64_t{0});
        for (std::size_t i = 0; missing > 0; i = (i + 1) % nc, --missing) ++n[order[i]];
        return n;
    }
    const Real target = q.filling * pi * m.radius * m.radius * m.length * (1 - q.porosity);
    Real vol = 0;
    for (std::size_t c = 0; c < nc; ++c)
        vol += static_cast<Real>(n[c]) * ball_volume(q.sizes[c].diameter);
    for (std::size_t c : order) { // one more ball of a class if it brings the volume closer
        const Real v = ball_volume(q.sizes[c].diameter);
        if (std::abs(vol + v - target) < std::abs(vol - target)) {
            ++n[c];
            vol += v;
        }
    }
    return n;
}

std::vector<Ball> place(const ChargeRequest& q, const MillSpace& m) {
    const std::vector<std::int64_t> n = balls_for_filling(q, m);
    const std::size_t nc = q.sizes.size();
    const std::int64_t total = std::accumulate(n.begin(), n.end(), std::int64_t{0});
    if (total > std::numeric_limits<std::int32_t>::max())
        bad(q.count > 0 ? "charge.count" : "charge.filling",
            fmt::format("{} balls is more than this generator handles (2^31 - 1)", total));
    std::vector<std::size_t> order(nc); // largest first
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return q.sizes[a].diameter > q.sizes[b].diameter;
    });

    std::vector<Ball> balls;
    balls.reserve(static_cast<std::size_t>(total));
    std::vector<Grid> grids; // one per class already placed, in `order`
    grids.reserve(nc);

    for (std::size_t oi = 0; oi < nc; ++oi) {
        const std::size_t c = order[oi];
        const Real d = q.sizes[c].diameter;
        const Real r = d / 2;
        grids.emplace_back(d);
        if (n[c] == 0) continue;
        const Real s = 1.05 * d;           // nearest-neighbour distance of the FCC sites
        const Real a = s * std::sqrt(2.0); // cubic cell of the FCC lattice
        const Real jit = 0.45 * (s - d) / std::sqrt(3.0); // per coordinate: |jitter| <= 0.45 (s-d)
        const Real rc = m.clearance_radius - r;           // centres within r_xy <= rc
        // Along z the jitter shrinks to the room there is, so a one-ball slice (L ~ d) still
        // gets its single layer of sites at z = L / 2.
        const Real jz = std::min(jit, std::max<Real>(0, (m.length - d) / 2));
        const Real z_lo = r + jz, z_hi = m.length - r - jz;
        const Real y_lo = -rc + jit;
        std::int64_t placed = 0;
        const std::uint64_t cls_hash = mix(q.seed ^ mix(0x5bd1e995ull + c));

        auto fits = [&](const Vec3& p) {
            if (p.x() * p.x() + p.y() * p.y() > rc * rc || p.z() < r || p.z() > m.length - r)
                return false;
            for (std::size_t gi = 0; gi <= oi; ++gi) {
                const Grid& g = grids[gi];
                const Real rk = q.sizes[order[gi]].diameter / 2;
                const Real reach = r + rk;
                const auto span = static_cast<std::int64_t>(std::ceil(reach / g.cell()));
                const std::int64_t ci = g.index(p.x()), cj = g.index(p.y()), ck = g.index(p.z());
                const Real lim = reach * (1 + 1e-12);
                for (std::int64_t i = ci - span; i <= ci + span; ++i)
                    for (std::int64_t j = cj - span; j <= cj + span; ++j)
                        for (std::int64_t k = ck - span; k <= ck + span; ++k) {
                            const auto* cell = g.at(i, j, k);
                            if (cell == nullptr) continue;
                            for (std::int32_t b : *cell) {
                                const Vec3 dv = balls[static_cast<std::size_t>(b)].position - p;
                                if (dv.squaredNorm() < lim * lim) return false;
                            }
                        }
            }
            return true;
        };

        const Real half = a / 2;
        const std::int64_t n_planes =
            static_cast<std::int64_t>(std::floor((2 * rc - 2 * jit) / half)) + 1;
        for (std::int64_t pl = 0; pl < n_planes && placed < n[c]; ++pl) {
            const Real y = y_lo + static_cast<Real>(pl) * half;
            const Real xr = std::sqrt(std::max<Real>(0, rc * rc - y * y));
            // Square lattice of side a in (x, z), two interleaved sub-lattices per plane.
            for (int sub = 0; sub < 2 && placed < n[c]; ++sub) {
                const bool odd = (pl % 2) != 0;
                const Real xo = (sub == 0) == odd ? half : 0; // x offset of this sub-lattice
                const Real zo = sub == 0 ? 0 : half;
                const Real z_room = z_hi - z_lo - zo;
                const auto iz_n =
                    z_room < 0 ? 0 : static_cast<std::int64_t>(std::floor(z_room / a)) + 1;
                const auto ix_lo = static_cast<std::int64_t>(std::ceil((-xr - xo) / a));
                const auto ix_hi = static_cast<std::int64_t>(std::floor((xr - xo) / a));
                for (std::int64_t iz = 0; iz < iz_n && placed < n[c]; ++iz) {
                    for (std::int64_t ix = ix_lo; ix <= ix_hi && placed < n[c]; ++ix) {
                        std::uint64_t h = mix(cls_hash ^ mix(static_cast<std::uint64_t>(pl)));
                        h = mix(h ^ static_cast<std::uint64_t>(ix + (1ll << 40)));
                        h = mix(h ^ static_cast<std::uint64_t>(iz) ^
                                (static_cast<std::uint64_t>(sub) << 62));
                        const Real h1 = unit(mix(h + 1)), h2 = unit(mix(h + 2)),
                                   h3 = unit(mix(h + 3));
                        const Vec3 p(xo + static_cast<Real>(ix) * a + jit * h1, y + jit * h2,
                                     z_lo + zo + static_cast<Real>(iz) * a + jz * h3);
                        if (!fits(p)) continue;
                        grids.back().insert(p, static_cast<std::int32_t>(balls.size()));
                        balls.push_back({p, r, static_cast<int>(c)});
                        ++placed;
                    }
                }
            }
        }
        if (placed < n[c])
            bad(q.count > 0 ? "charge.count" : "charge.filling",
                fmt::format("cannot fit {} balls of diameter {} m in the mill (placed "
                            "{}; {} balls in all); use a lower filling or count",
                            n[c], d, placed, total));
    }
    return balls;
}

Real solid_volume(const std::vector<Ball>& balls) {
    Real v = 0;
    for (const Ball& b : balls) v += ball_volume(2 * b.radius);
    return v;
}

} // namespace mw::charge
