#pragma once
/// \file
/// The ball-wall contacts of the owned balls, a batch at a time: a WallSource says which balls
/// to visit and finds each one's contacts (geometry::WallContact); the driver keeps each
/// contact's state by (ball, wall slot) in the ContactStore, gathers the contacts into the lanes
/// of a WallBatch, evaluates the law on a full batch at once (batch.hpp) and adds forces and
/// torques in contact order: the same sums as one contact at a time. What is booked is the
/// tally's (a WallTally).
#include "millwear/contact/batch.hpp"
#include "millwear/contact/coef_table.hpp"
#include "millwear/contact/contact_store.hpp"
#include "millwear/geometry/wall_contact.hpp"
#include "millwear/particles/store.hpp"

#include <algorithm>
#include <array>
#include <concepts>
#include <cstdint>

namespace mw::contact {

/// The walls as a driver sees them: size() balls to visit, ball(u) the local index of the u-th
/// (ascending), for_each_contact(u, centre, radius, f) calls f(const geometry::WallContact&)
/// for every contact of that ball, and sparse() says the visited balls are a scattered few (the
/// driver then fetches their data ahead).
template <class S>
concept WallSource = requires(const S& s, std::size_t u, const Vec3& x, Real r,
                              void (*f)(const geometry::WallContact&)) {
    { s.size() } -> std::convertible_to<std::size_t>;
    { s.ball(u) } -> std::convertible_to<std::size_t>;
    { s.sparse() } -> std::convertible_to<bool>;
    s.for_each_contact(u, x, r, f);
};

/// One lane of a wall batch, as the tally sees it.
struct WallLane {
    std::size_t ball, record; ///< the ball (local index) and its wall record of this step
    int facet;                ///< the wall facet (-1: an analytic wall)
    geometry::WallKind kind;
    Vec3 point; ///< the contact point [m]
};

/// What a wall driver books through: batch(b, lanes, m) after lanes [0, m) of `b` are evaluated
/// (b.f the force on the ball), ended(state) for a contact that ends (only when events() is
/// true), done() after the last batch.
template <class T>
concept WallTally = requires(T& t, const T& ct, const WallBatch& b, const WallLane* lanes, int m,
                             const ContactState& st) {
    t.batch(b, lanes, m);
    t.ended(st);
    { ct.events() } -> std::convertible_to<bool>;
    t.done();
};

/// Forces and torques of the contacts of `src`'s balls (local particles of `p`) added to p's
/// force and torque arrays, the wall records of `contacts` advanced by dt [s], and every contact
/// booked through `tally`. Returns the largest overlap / radius.
template <class Law, WallSource Source, WallTally Tally>
Real compute_wall_forces(const Law& law, const CoefTable& coefs, ParticleStore& p,
                         const Source& src, ContactStore& contacts, Real dt, Tally& tally) {
    constexpr int B = batch_size;
    using Coef = typename Law::Coef;
    const Coef* wall_coefs = coefs.wall_coefs<Law>();
    const std::size_t n_mat = coefs.n_materials();
    const std::uint8_t* cls = coefs.class_of();
    const bool events = tally.events();
    Real max_ratio = 0;
    const std::vector<WallRecord>& prev = contacts.wall_records();
    std::vector<WallRecord>& next = contacts.begin_wall_records();

    WallBatch wb;
    std::array<WallLane, B> lanes;
    std::array<Coef, B> lane_coef; // without a class table: the constants per contact
    int m = 0;
    const auto flush = [&] {
        if (m == 0) return;
        bool uniform = wall_coefs != nullptr;
        for (int q = 1; q < m && uniform; ++q) uniform = wb.coef[q] == wb.coef[0];
        evaluate_wall_batch(law, wall_coefs != nullptr ? wall_coefs : lane_coef.data(), wb, m,
                            uniform, dt);
        for (int q = 0; q < m; ++q) {
            const WallLane& ln = lanes[static_cast<std::size_t>(q)];
            const std::size_t i = ln.ball;
            const Vec3 force(wb.f[0][q], wb.f[1][q], wb.f[2][q]);
            const Vec3 normal(wb.n[0][q], wb.n[1][q], wb.n[2][q]);
            const Real radius = p.radius[i];
            const Vec3 lever = radius * normal;
            p.force[i] += force;
            p.torque[i] += lever.cross(force);
            max_ratio = std::max(max_ratio, wb.overlap[q] / radius);
            next[ln.record].state = wb.state(q);
        }
        tally.batch(wb, lanes.data(), m);
        m = 0;
    };

    const std::size_t n_visit = src.size();
    const bool sparse = src.sparse();
    std::size_t cursor = 0; // prev is sorted by ball
    // The balls of a sparse source are scattered through the store (the balls at the walls):
    // their data is fetched a few balls ahead, else every one waits for its position.
    constexpr std::size_t ahead = 8;
    for (std::size_t u = 0; u < n_visit; ++u) {
        const std::size_t i = src.ball(u);
        const auto li = static_cast<LocalIndex>(i);
        if (sparse && u + ahead < n_visit) {
            const std::size_t j = src.ball(u + ahead);
            __builtin_prefetch(p.position.raw().data() + 3 * j);
            __builtin_prefetch(p.velocity.raw().data() + 3 * j);
            __builtin_prefetch(p.omega.raw().data() + 3 * j);
            __builtin_prefetch(p.radius.data() + j);
        }
        const std::size_t prev_begin = cursor;
        while (cursor < prev.size() && prev[cursor].ball == li) ++cursor;
        const std::size_t prev_end = cursor;
        const std::size_t next_begin = next.size();
        const Vec3 x = p.position[i];
        const Real radius = p.radius[i];
        auto on_contact = [&](const geometry::WallContact& c) {
            ContactState st{};
            for (std::size_t q = prev_begin; q < prev_end; ++q)
                if (prev[q].slot == c.slot) {
                    st = prev[q].state;
                    break;
                }
            const Vec3 lever = radius * c.normal;
            const Vec3 vb = p.velocity[i] + p.omega[i].cross(lever);
            const Vec3 v_rel = c.wall_velocity - vb;
            // the constants of this ball class against this wall material, precomputed
            // (CoefTable), or the same values computed here
            if (wall_coefs != nullptr) {
                wb.coef[m] = static_cast<std::int32_t>(std::size_t{cls[i]} * n_mat + c.material);
            } else {
                lane_coef[static_cast<std::size_t>(m)] = law.coef(
                    coefs.params<Law>()(p.material[i], c.material), radius, mass_of(p, i), dt);
                wb.coef[m] = m;
            }
            for (int q = 0; q < 3; ++q) {
                wb.n[q][m] = c.normal[q];
                wb.v[q][m] = v_rel[q];
            }
            wb.overlap[m] = c.overlap;
            wb.set_state(m, st);
            lanes[static_cast<std::size_t>(m)] = {i, next.size(), c.facet, c.kind, c.point};
            next.push_back({li, c.slot, st});
            if (++m == B) flush();
        };
        src.for_each_contact(u, x, radius, on_contact);
        // Contacts of this ball that ended this step: collision events.
        if (events) {
            for (std::size_t q = prev_begin; q < prev_end; ++q) {
                bool alive = false;
                for (std::size_t s = next_begin; s < next.size(); ++s)
                    alive = alive || next[s].slot == prev[q].slot;
                if (!alive) tally.ended(prev[q].state);
            }
        }
    }
    flush();
    contacts.end_wall_records();
    tally.done();
    return max_ratio;
}

} // namespace mw::contact
