#pragma once
/// \file
/// The walls of a scene: the static walls of a generic scene (planes, meshes), or a mill liner
/// (shell, end walls and lifters turning at omega about z, plus static meshes). One closed list;
/// the engine dispatches once per step, not per contact.
#include "millwear/geometry/walls.hpp"
#include "millwear/liner/mill.hpp"

#include <variant>

namespace mw::sim {

/// A mill liner turning at a constant rate: mill rotation angle = rotation0 + omega t.
struct MillWalls {
    liner::MillLiner liner;
    Real omega = 0;     ///< [rad/s], > 0 anticlockwise seen from +z
    Real rotation0 = 0; ///< rotation at t = 0 [rad]
};

/// Mill angle of lifter k's centre line (the middle of its arc [s_0, s_n]) at a mill rotation
/// [rad]: theta_k - s_mid / R (docs/physics.md §3).
inline Real lifter_centre_angle(const liner::MillLiner& l, int k, Real rotation) {
    const auto& s = l.grid().s_nodes;
    const Real s_mid = s.empty() ? 0.0 : 0.5 * (s.front() + s.back());
    return l.leading_edge_angle(k, rotation) - s_mid / l.radius();
}

class Walls {
public:
    Walls() = default;
    explicit Walls(geometry::StaticWalls w)
        : v_(std::move(w)) {}
    explicit Walls(MillWalls m)
        : v_(std::move(m)) {}

    bool is_mill() const noexcept { return std::holds_alternative<MillWalls>(v_); }
    const MillWalls* mill() const noexcept { return std::get_if<MillWalls>(&v_); }
    MillWalls* mill_mut() noexcept { return std::get_if<MillWalls>(&v_); }
    const geometry::StaticWalls* statics() const noexcept {
        return std::get_if<geometry::StaticWalls>(&v_);
    }
    Real omega() const noexcept {
        const MillWalls* m = mill();
        return m ? m->omega : 0.0;
    }
    Real rotation(Real t) const noexcept {
        const MillWalls* m = mill();
        return m ? m->rotation0 + m->omega * t : 0.0;
    }
    int n_slots() const {
        return std::visit([](const auto& w) { return slots(w); }, v_);
    }
    int n_facets() const {
        return std::visit([](const auto& w) { return facets(w); }, v_);
    }
    /// Slots below this are the analytic walls' (a mill's shell and end walls, 0 to 2; the
    /// planes of static walls); the meshes' (lifters, static meshes) follow.
    int n_analytic_slots() const {
        const MillWalls* m = mill();
        return m ? 3 : std::get<geometry::StaticWalls>(v_).n_planes();
    }
    int n_lifters() const {
        const MillWalls* m = mill();
        return m ? m->liner.n_lifters() : 0;
    }

    /// f(const WallContact&) for every contact of the sphere with any wall at time t.
    template <class F> void for_each_contact(const Vec3& centre, Real radius, Real t, F&& f) const {
        if (const auto* m = mill())
            m->liner.for_each_contact(centre, radius, m->rotation0 + m->omega * t, m->omega, f);
        else
            std::get<geometry::StaticWalls>(v_).for_each_contact(centre, radius, f);
    }

    /// Visit the concrete wall set once (the engine's wall loop is instantiated per alternative).
    template <class F> decltype(auto) visit(F&& f) const {
        return std::visit(std::forward<F>(f), v_);
    }

private:
    static int slots(const geometry::StaticWalls& w) { return w.n_slots(); }
    static int slots(const MillWalls& m) { return m.liner.n_slots(); }
    static int facets(const geometry::StaticWalls& w) { return w.n_facets(); }
    static int facets(const MillWalls& m) { return m.liner.n_facets(); }
    std::variant<geometry::StaticWalls, MillWalls> v_;
};

} // namespace mw::sim
