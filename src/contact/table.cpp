#include "millwear/contact/table.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mw::contact {
namespace {

// A LawConfig is built from a validated case (io::load_case refuses bad values with the case
// file, the dotted key and the allowed range) or by a program: a value out of range here is the
// caller's mistake, named by the function and the LawConfig field.
void require(bool ok, const char* where, const std::string& field, const std::string& why) {
    if (!ok)
        throw std::invalid_argument(
            fmt::format("contact::{}: LawConfig {} {} (a LawConfig holds validated values)", where,
                        field, why));
}

std::string pair_field(const LawConfig& cfg, std::size_t a, std::size_t b, const char* what) {
    return fmt::format("pairs[{}] ({}-{}).{}", a * cfg.materials.size() + b, cfg.materials[a].name,
                       cfg.materials[b].name, what);
}

void validate(const LawConfig& cfg, const char* where) {
    const std::size_t n = cfg.materials.size();
    require(n > 0, where, "materials", "must not be empty");
    require(n <= std::size_t{std::numeric_limits<TypeId>::max()} + 1, where, "materials",
            fmt::format("must hold at most {} entries (TypeId), got {}",
                        std::size_t{std::numeric_limits<TypeId>::max()} + 1, n));
    require(cfg.pairs.size() == n * n, where, "pairs",
            fmt::format("must hold n x n = {} entries for {} materials, got {}", n * n, n,
                        cfg.pairs.size()));
    for (std::size_t i = 0; i < n; ++i) {
        const auto& m = cfg.materials[i];
        const std::string k = fmt::format("materials[{}] ({})", i, m.name);
        require(std::isfinite(m.density) && m.density > 0, where, k + ".density",
                fmt::format("must be > 0 kg/m^3, got {}", m.density));
        if (cfg.model == ContactModel::hertz) {
            require(std::isfinite(m.youngs_modulus) && m.youngs_modulus > 0, where,
                    k + ".youngs_modulus", fmt::format("must be > 0 Pa, got {}", m.youngs_modulus));
            require(m.poisson_ratio > -1 && m.poisson_ratio < 0.5, where, k + ".poisson_ratio",
                    fmt::format("must be in (-1, 0.5), got {}", m.poisson_ratio));
        }
    }
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = 0; b < n; ++b) {
            const PairProps& p = cfg.pairs[a * n + b];
            require(p.restitution > 0 && p.restitution <= 1, where,
                    pair_field(cfg, a, b, "restitution"),
                    fmt::format("must be in (0, 1], got {}", p.restitution));
            require(std::isfinite(p.friction) && p.friction >= 0, where,
                    pair_field(cfg, a, b, "friction"),
                    fmt::format("must be >= 0, got {}", p.friction));
            const PairProps& q = cfg.pairs[b * n + a];
            require(p.restitution == q.restitution && p.friction == q.friction, where,
                    pair_field(cfg, a, b, "friction and restitution"),
                    fmt::format("must equal those of pairs[{}] ({}-{}): the table is symmetric",
                                b * n + a, cfg.materials[b].name, cfg.materials[a].name));
        }
    if (cfg.model == ContactModel::linear) {
        require(std::isfinite(cfg.k_n) && cfg.k_n > 0, where, "k_n",
                fmt::format("must be > 0 N/m, got {}", cfg.k_n));
        require(std::isfinite(cfg.k_t) && cfg.k_t > 0, where, "k_t",
                fmt::format("must be > 0 N/m, got {}", cfg.k_t));
        require(std::isfinite(cfg.tangential_damping_ratio) && cfg.tangential_damping_ratio >= 0,
                where, "tangential_damping_ratio",
                fmt::format("must be >= 0, got {}", cfg.tangential_damping_ratio));
    }
}

} // namespace

Real damping_ratio(Real e) noexcept {
    const Real l = std::log(e);
    return -l / std::sqrt(l * l + pi * pi);
}

Real linear_clamped_restitution(Real e) noexcept {
    const Real z = damping_ratio(e);
    if (z == 0) return 1;
    const Real s = std::sqrt(1 - z * z);
    const Real tau = pi - std::atan2(2 * z * s, 1 - 2 * z * z);
    return std::exp(-z * tau / s) * std::sin(tau) / (2 * z * s);
}

Real effective_youngs(const MaterialProps& a, const MaterialProps& b) noexcept {
    return 1 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus +
                (1 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus);
}

Real effective_shear(const MaterialProps& a, const MaterialProps& b) noexcept {
    return 1 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus +
                2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus);
}

AnyLaw make_law(const LawConfig& cfg) {
    validate(cfg, "make_law");
    const std::size_t n = cfg.materials.size();
    if (cfg.model == ContactModel::linear) {
        PairTable<LinearLaw::Params> t{n, std::vector<LinearLaw::Params>(n * n)};
        const Real sqrt_k = std::sqrt(cfg.k_n);
        for (std::size_t k = 0; k < n * n; ++k) {
            const PairProps& p = cfg.pairs[k];
            const Real damp = 2 * damping_ratio(p.restitution) * sqrt_k;
            t.data[k] = {.k_n = cfg.k_n,
                         .k_t = cfg.k_t,
                         .damp_n = damp,
                         .damp_t = cfg.tangential_damping_ratio * damp,
                         .mu = p.friction};
        }
        return std::pair{LinearLaw{.tensile = cfg.tensile}, std::move(t)};
    }
    PairTable<HertzMindlinLaw::Params> t{n, std::vector<HertzMindlinLaw::Params>(n * n)};
    for (std::size_t a = 0; a < n; ++a)
        for (std::size_t b = 0; b < n; ++b) {
            const PairProps& p = cfg.pairs[a * n + b];
            const Real es = effective_youngs(cfg.materials[a], cfg.materials[b]);
            const Real gs = effective_shear(cfg.materials[a], cfg.materials[b]);
            t.data[a * n + b] = {.e_star = es,
                                 .g_star = gs,
                                 .damp = 2 * std::sqrt(Real(5) / 6) * damping_ratio(p.restitution),
                                 .t_ratio = std::sqrt(4 * gs / es),
                                 .mu = p.friction};
        }
    return std::pair{HertzMindlinLaw{.tensile = cfg.tensile}, std::move(t)};
}

Real hertz_contact_time(Real e_star, Real m_eff, Real r_eff, Real v) noexcept {
    const Real d_max = std::pow(15 * m_eff * v * v / (16 * e_star * std::sqrt(r_eff)), Real(0.4));
    return 2.9432 * d_max / v;
}

Real critical_time_scale(const LawConfig& cfg, std::span<const BallSize> balls,
                         std::span<const TypeId> wall_materials, Real v_ref) {
    constexpr const char* where = "critical_time_scale";
    validate(cfg, where);
    const auto need = [](bool ok, const std::string& what) {
        if (!ok) throw std::invalid_argument("contact::critical_time_scale: " + what);
    };
    need(!balls.empty(), "no balls given (a scene without balls has no time step)");
    const std::size_t n = cfg.materials.size();
    Real m_min = std::numeric_limits<Real>::infinity();
    for (const BallSize& b : balls) {
        need(b.material < n, fmt::format("ball material index {} of {} materials", b.material, n));
        need(std::isfinite(b.mass) && b.mass > 0,
             fmt::format("a ball's mass must be > 0 kg, got {}", b.mass));
        need(std::isfinite(b.radius) && b.radius > 0,
             fmt::format("a ball's radius must be > 0 m, got {}", b.radius));
        m_min = std::min(m_min, b.mass);
    }
    for (const TypeId w : wall_materials)
        need(w < n, fmt::format("wall material index {} of {} materials", w, n));
    if (cfg.model == ContactModel::linear) return 2 * std::sqrt(m_min / cfg.k_n);
    need(std::isfinite(v_ref) && v_ref > 0,
         fmt::format("the reference speed must be > 0 m/s, got {}", v_ref));
    Real t = std::numeric_limits<Real>::infinity();
    for (std::size_t i = 0; i < balls.size(); ++i) {
        const BallSize& a = balls[i];
        const MaterialProps& ma = cfg.materials[a.material];
        for (std::size_t j = i; j < balls.size(); ++j) { // ball-ball, each pair of materials once
            const BallSize& b = balls[j];
            const Real e_star = effective_youngs(ma, cfg.materials[b.material]);
            t = std::min(t, hertz_contact_time(e_star, a.mass * b.mass / (a.mass + b.mass),
                                               a.radius * b.radius / (a.radius + b.radius), v_ref));
        }
        for (const TypeId w : wall_materials) // ball-wall: the wall is rigid and flat
            t = std::min(t, hertz_contact_time(effective_youngs(ma, cfg.materials[w]), a.mass,
                                               a.radius, v_ref));
    }
    return t;
}

} // namespace mw::contact
