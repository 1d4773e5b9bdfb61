#include "millwear/output/particles.hpp"

#include <vector>

namespace mw::output {

ParticleRows owned_rows(const ParticleStore& s, std::int64_t n_total) {
    const std::size_t n = s.n_owned;
    return ParticleRows{std::span<const StoreId>(s.id).first(n),
                        s.position.raw().first(3 * n),
                        s.velocity.raw().first(3 * n),
                        s.omega.raw().first(3 * n),
                        std::span<const Real>(s.radius).first(n),
                        n_total};
}

void write_final_state(H5File& f, const ParticleRows& p, double time) {
    const std::int64_t n = p.n_total;
    f.write_by_id("/particles/final/position", p.ids, p.position, 3, n, "m");
    f.write_by_id("/particles/final/velocity", p.ids, p.velocity, 3, n, "m/s");
    f.write_by_id("/particles/final/angular_velocity", p.ids, p.angular_velocity, 3, n, "rad/s");
    f.write_by_id("/particles/final/radius", p.ids, p.radius, 1, n, "m");
    std::vector<std::int64_t> id_values(p.ids.size());
    for (std::size_t i = 0; i < id_values.size(); ++i) id_values[i] = p.ids[i];
    f.write_by_id("/particles/final/id", p.ids, std::span<const std::int64_t>(id_values), 1, n);
    f.attr("/particles/final", "time", time, "s");
}

TrajectoryWriter::TrajectoryWriter(H5File& f, std::int64_t n_total)
    : position_(f.series("/particles/trajectory/position", 3, n_total, "m"))
    , velocity_(f.series("/particles/trajectory/velocity", 3, n_total, "m/s"))
    , angular_velocity_(f.series("/particles/trajectory/angular_velocity", 3, n_total, "rad/s")) {}

void TrajectoryWriter::append(const ParticleRows& p, double time) {
    position_.append(p.ids, p.position, time);
    velocity_.append(p.ids, p.velocity, time);
    angular_velocity_.append(p.ids, p.angular_velocity, time);
}

} // namespace mw::output
