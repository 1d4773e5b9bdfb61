#pragma once
/// \file
/// Per-material-pair parameter tables and the closed list of built contact laws.
#include "millwear/contact/laws.hpp"

#include <cstddef>
#include <span>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace mw::contact {

struct MaterialProps {
    std::string name;
    Real density;        ///< [kg/m^3], > 0
    Real youngs_modulus; ///< E [Pa], > 0 (used by the Hertz model)
    Real poisson_ratio;  ///< nu, in (-1, 0.5) (used by the Hertz model)
};

/// Per unordered pair of materials.
struct PairProps {
    Real friction;    ///< mu >= 0
    Real restitution; ///< e in (0, 1]
};

struct LawConfig {
    ContactModel model = ContactModel::linear;
    TensileMode tensile = TensileMode::clamp;
    Real k_n = 0, k_t = 0, tangential_damping_ratio = 0.75; ///< linear model [N/m], [N/m], C_t/C_n
    std::vector<MaterialProps> materials;
    std::vector<PairProps> pairs; ///< row-major n x n, symmetric
};

/// Row-major (material a, material b) table of per-pair law constants.
template <class P> struct PairTable {
    std::size_t n = 0;
    std::vector<P> data;
    const P& operator()(TypeId a, TypeId b) const { return data[a * n + b]; }
};

/// The closed list of built laws: the only place to edit when a law is added.
using AnyLaw = std::variant<std::pair<LinearLaw, PairTable<LinearLaw::Params>>,
                            std::pair<HertzMindlinLaw, PairTable<HertzMindlinLaw::Params>>>;

/// The per-pair constants of `cfg`. `cfg` holds validated values (a case's are validated by
/// io::load_case, which names the case file, the dotted key and the allowed range): a value out
/// of the ranges documented above, a pair table that is not n x n and symmetric, or no materials
/// are the caller's mistake, and throw std::invalid_argument naming the LawConfig field.
AnyLaw make_law(const LawConfig& cfg);

/// Damping factor -ln(e)/sqrt(ln^2 e + pi^2) = -beta in [0, 1): the damping ratio zeta of the
/// linear oscillator that has restitution e (C_n = 2 zeta sqrt(m* k_n)).
Real damping_ratio(Real restitution) noexcept;

/// Effective restitution of the linear law with TensileMode::clamp for a head-on pair whose
/// TensileMode::allow restitution is e (closed form, docs/contact.md): with zeta =
/// damping_ratio(e), s = sqrt(1 - zeta^2), the force k delta + C delta' vanishes at phase tau* = pi
/// - atan2(2 zeta s, 1 - 2 zeta^2) and e_clamp = exp(-zeta tau*/s) sin(tau*)/(2 zeta s).
Real linear_clamped_restitution(Real restitution) noexcept;

/// Effective stiffnesses of two materials [Pa]: 1/E* = sum (1-nu^2)/E, 1/G* = sum 2(2-nu)(1+nu)/E.
Real effective_youngs(const MaterialProps& a, const MaterialProps& b) noexcept;
Real effective_shear(const MaterialProps& a, const MaterialProps& b) noexcept;

/// Undamped Hertz contact duration [s] of a head-on impact at speed v [m/s] of two bodies with
/// effective modulus e_star [Pa], mass m_eff [kg] and radius r_eff [m]:
///   t_c = 2.9432 delta_max / v,  delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^{2/5}
///       = 2.868 (m*^2 / (R* E*^2 v))^{1/5}.
Real hertz_contact_time(Real e_star, Real m_eff, Real r_eff, Real v) noexcept;

/// The smallest ball of one ball material of a scene.
struct BallSize {
    TypeId material = 0; ///< index into LawConfig::materials
    Real mass = 0;       ///< [kg], > 0
    Real radius = 0;     ///< [m], > 0
};

/// Largest stable/accurate time-step scale [s] of a scene whose balls are `balls` (one entry per
/// ball material: its smallest ball) and whose walls are of `wall_materials`.
/// Linear: 2 sqrt(m_min / k_n), m_min the smallest ball mass (docs/physics.md §2, Kalala eq. 3.8:
/// dt = that / f).
/// Hertz: the shortest hertz_contact_time() at the impact speed v_ref over the pairs that can
/// meet, each with its own E*: every pair of ball materials (m* = m_a m_b / (m_a + m_b),
/// R* = r_a r_b / (r_a + r_b) of their smallest balls) and every ball material against every
/// wall material (m* = m, R* = r: a wall is rigid, and the laws take R* = r for it). Two walls
/// never meet, so a near-rigid wall (E = 1e20) enters only through its E* with the balls.
/// Preconditions (std::invalid_argument when broken): at least one ball, masses, radii and v_ref
/// > 0, material indices in range, and a cfg that make_law() accepts.
Real critical_time_scale(const LawConfig& cfg, std::span<const BallSize> balls,
                         std::span<const TypeId> wall_materials, Real v_ref);

} // namespace mw::contact
