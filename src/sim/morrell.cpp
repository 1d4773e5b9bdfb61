// Morrell's net power from toe and shoulder (Morrell 1993, 1996; docs/output.md).
#include "millwear/sim/morrell.hpp"

#include <cmath>
#include <limits>

namespace mw::sim {

MorrellPower morrell_power(const MorrellInput& in) {
    constexpr Real nan = std::numeric_limits<Real>::quiet_NaN();
    MorrellPower m;
    m.power = m.theta_t = m.theta_s = m.arc = m.z = m.t_f = m.t_c = m.beta = m.r_i = nan;
    auto wrap = [](Real a) { // into [0, 2 pi)
        Real w = std::fmod(a, 2 * pi);
        return w < 0 ? w + 2 * pi : w;
    };
    const Real deg = pi / 180;
    if (!std::isfinite(in.toe_deg) || !std::isfinite(in.shoulder_deg)) return m;
    if (!(in.length > 0 && in.radius > 0 && in.rev_per_s > 0 && in.density > 0 && in.filling > 0 &&
          in.filling < 1 && in.gravity > 0))
        return m;
    m.theta_t = wrap((in.toe_deg + 90) * deg);
    m.theta_s = wrap((in.shoulder_deg + 90) * deg);
    m.arc = wrap(m.theta_s - m.theta_t); // Morrell's 2 pi + theta_S - theta_T
    const Real J = in.filling, rm = in.radius;
    const Real lift = std::sin(m.theta_s) - std::sin(m.theta_t);
    m.z = std::pow(1 - J, 0.4532);
    const Real full = 1 - 2 * pi * J / m.arc; // (r_i / r_m)^2 with all of the charge active
    if (!(m.arc > 0) || full < 0 || lift <= 0) return m;
    const Real rbar = 0.5 * rm * (1 + std::sqrt(full));
    m.t_f = std::sqrt(2 * rbar * lift / in.gravity);
    m.t_c = m.arc / (2 * pi * 0.5 * in.rev_per_s);
    m.beta = m.t_c / (m.t_f + m.t_c);
    m.r_i = rm * std::sqrt(1 - 2 * pi * m.beta * J / m.arc);
    const Real z = m.z, ri = m.r_i;
    m.power = pi * in.gravity * in.length * in.density * in.rev_per_s * rm / (3 * (rm - z * ri)) *
              (2 * rm * rm * rm - 3 * z * rm * rm * ri + ri * ri * ri * (3 * z - 2)) * lift;
    return m;
}

} // namespace mw::sim
