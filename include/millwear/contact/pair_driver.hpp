#pragma once
/// \file
/// The ball-ball contacts of a pair list, a batch at a time (batch.hpp): listed pairs are tested
/// in list order; touching ones are gathered into the lanes of a PairBatch, which the vectorised
/// law evaluates at once, and forces, torques and contact states are scattered back in list
/// order. Every force, torque and energy is summed in the order of a one-pair-at-a-time loop.
///
/// What is booked is the tally's (a PairTally): the driver calls it once per evaluated batch,
/// once per collision event that ends, and once at the end.
#include "millwear/contact/batch.hpp"
#include "millwear/contact/coef_table.hpp"
#include "millwear/contact/contact_store.hpp"
#include "millwear/neighbor/verlet_list.hpp"
#include "millwear/particles/store.hpp"

#include <algorithm>
#include <concepts>
#include <cstdint>

namespace mw::contact {

/// What a pair driver books through: batch(b, lane_a, lane_b, m) after lanes [0, m) of `b` are
/// evaluated (lane i is the pair (lane_a[i], lane_b[i]), local indices), ended(state) for a
/// contact that ends (its last state), done() after the last batch.
template <class T>
concept PairTally = requires(T& t, const PairBatch& b, const LocalIndex* ix, int m,
                             const ContactState& st) {
    t.batch(b, ix, ix, m);
    t.ended(st);
    t.done();
};

namespace detail {

/// Pass 1 of the pair loop: tests listed pairs from k on, in list order, until B of them touch or
/// B collision events (a contact starts or ends) are found, and returns the next pair to test.
/// No branch depends on the outcome (half the pairs of a dense charge touch: such a branch is
/// mispredicted half the time): every pair's distance is written to lane m and lane_pair[m], and
/// only a touching pair advances m; every pair is written to ev[ne] and only an event advances
/// ne. `Mode`: how the contact distance is found (one class: a constant; class table; radii).
template <PairConstants Mode, class Coef>
[[gnu::always_inline]] inline std::size_t
scan_pairs(std::size_t k, std::size_t np, const LocalIndex* pa, const LocalIndex* pb, const Real* x,
           const Real* radius, const std::uint64_t* live, const std::uint8_t* cls,
           std::int32_t n_cls, const Coef* coefs, PairBatch& bt, std::size_t* lane_pair, int& m,
           std::size_t* ev, int& ne) noexcept {
    constexpr int B = batch_size;
    const Real rsum2_one = Mode == PairConstants::one_class ? coefs[0].rsum2 : Real(0);
    for (; k < np && m < B && ne < B; ++k) {
        const auto a = static_cast<std::size_t>(pa[k]);
        const auto b = static_cast<std::size_t>(pb[k]);
        const Real dx = x[3 * b] - x[3 * a], dy = x[3 * b + 1] - x[3 * a + 1],
                   dz = x[3 * b + 2] - x[3 * a + 2];
        const Real dist2 = Vec3(dx, dy, dz).squaredNorm(); // Eigen's order: as the laws
        std::int32_t ci = 0;
        Real rsum2 = rsum2_one;
        if constexpr (Mode == PairConstants::class_table) {
            ci = cls[a] * n_cls + cls[b];
            rsum2 = coefs[ci].rsum2;
        } else if constexpr (Mode == PairConstants::per_contact) {
            const Real rsum = radius[a] + radius[b];
            rsum2 = rsum * rsum;
        }
        const bool touching = dist2 < rsum2;
        ev[ne] = k;
        ne += touching != (((live[k >> 6] >> (k & 63)) & 1u) != 0) ? 1 : 0;
        bt.coef[m] = ci;
        bt.dx[m] = dx;
        bt.dy[m] = dy;
        bt.dz[m] = dz;
        bt.d2[m] = dist2;
        lane_pair[m] = k;
        m += touching ? 1 : 0;
    }
    return k;
}

template <PairConstants Mode, class Law, PairTally Tally>
Real pair_loop(const Law& law, const CoefTable& coefs, ParticleStore& p,
               const neighbor::PairList& pairs, ContactStore& contacts, Real dt, Tally& tally) {
    constexpr bool ByClass = Mode != PairConstants::per_contact;
    using Coef = BallPairCoef<Law>;
    constexpr int B = batch_size;
    Real max_ratio = 0;
    const Coef* class_coefs = nullptr;
    if constexpr (ByClass) class_coefs = coefs.pair_coefs<Law>();
    const auto n_cls = static_cast<std::int32_t>(coefs.classes().size());
    const std::uint8_t* cls = coefs.class_of();
    const Real* x = p.position.raw().data();
    const Real* v = p.velocity.raw().data();
    const Real* w = p.omega.raw().data();
    Real* f = p.force.raw().data();
    Real* t = p.torque.raw().data();
    const LocalIndex* pa = pairs.a.data();
    const LocalIndex* pb = pairs.b.data();
    neighbor::PairSlots& slots = contacts.slots();
    const std::size_t np = pairs.size();

    PairBatch bt;                    // the lanes (about 19 KB, in L1)
    LocalIndex lane_a[B], lane_b[B]; // the pair of each lane
    std::int32_t lane_slot[B];       // its entry in the contact store
    Coef lane_coef[ByClass ? 1 : B]; // per-lane constants without a class table
    int m = 0;                       // lanes filled
    bool uniform = true;             // all lanes share bt.coef[0]
    const auto flush = [&] {
        evaluate_batch(law, ByClass ? class_coefs : lane_coef, bt, m, uniform, dt);
        for (int i = 0; i < m; ++i) {
            const auto a = static_cast<std::size_t>(lane_a[i]);
            const auto b = static_cast<std::size_t>(lane_b[i]);
            for (int q = 0; q < 3; ++q) {
                f[3 * a + q] += bt.f[q][i];
                f[3 * b + q] -= bt.f[q][i];
                t[3 * a + q] += bt.ta[q][i];
                t[3 * b + q] += bt.tb[q][i];
            }
            contacts.state(lane_slot[i]) = bt.state(i);
            max_ratio = std::max(max_ratio, bt.ratio[i]);
        }
        tally.batch(bt, lane_a, lane_b, m);
        m = 0;
        uniform = true;
    };
    const auto ended = [&](const ContactState& st) { tally.ended(st); };

    std::size_t lane_pair[B]; // pass 1 -> pass 2: the listed pair of each touching lane
    std::size_t ev[B];        // pass 1: the pairs whose collision event starts or ends
    slots.sweep_begin();      // the pairs once each, in list order (events, then lanes, by batch)
    for (std::size_t k = 0; k < np;) {
        int ne = 0;
        k = scan_pairs<Mode>(k, np, pa, pb, x, p.radius.data(), slots.live_words(), cls, n_cls,
                             class_coefs, bt, lane_pair, m, ev, ne);
        for (int e = 0; e < ne; ++e) contacts.event(ev[e], ended); // in list order
        if (m < B && k < np) continue;                             // the batch is not full yet
        if (m == 0) continue;
        // Pass 2: the rest of each touching pair into its lane.
        for (int i = 0; i < m; ++i) {
            const std::size_t kk = lane_pair[i];
            const auto a = static_cast<std::size_t>(pa[kk]);
            const auto b = static_cast<std::size_t>(pb[kk]);
            if constexpr (!ByClass) {
                lane_coef[i] =
                    ball_pair_coef(law, coefs.params<Law>()(p.material[a], p.material[b]),
                                   p.radius[a], p.radius[b], mass_of(p, a), mass_of(p, b), dt);
                bt.coef[i] = i;
            }
            for (int q = 0; q < 3; ++q) {
                bt.va[q][i] = v[3 * a + q];
                bt.wa[q][i] = w[3 * a + q];
                bt.vb[q][i] = v[3 * b + q];
                bt.wb[q][i] = w[3 * b + q];
            }
            const std::int32_t s = slots.lane_slot(kk);
            bt.set_state(i, contacts.state(s));
            lane_a[i] = pa[kk];
            lane_b[i] = pb[kk];
            lane_slot[i] = s;
        }
        if constexpr (ByClass) {
            for (int i = 1; i < m; ++i) uniform = uniform && bt.coef[i] == bt.coef[0];
        } else {
            uniform = false;
        }
        flush();
    }
    slots.sweep_end();
    tally.done();
    return max_ratio;
}

} // namespace detail

/// Forces and torques of the touching pairs of `pairs` (built over the local particles of `p`)
/// added to p's force and torque arrays, the contact states of `contacts` advanced by dt [s],
/// and every contact booked through `tally`. Returns the largest overlap / smaller radius.
template <class Law, PairTally Tally>
Real compute_pair_forces(const Law& law, const CoefTable& coefs, ParticleStore& p,
                         const neighbor::PairList& pairs, ContactStore& contacts, Real dt,
                         Tally& tally) {
    switch (coefs.mode()) {
    case PairConstants::one_class:
        return detail::pair_loop<PairConstants::one_class>(law, coefs, p, pairs, contacts, dt,
                                                           tally);
    case PairConstants::class_table:
        return detail::pair_loop<PairConstants::class_table>(law, coefs, p, pairs, contacts, dt,
                                                             tally);
    case PairConstants::per_contact:
        break;
    }
    return detail::pair_loop<PairConstants::per_contact>(law, coefs, p, pairs, contacts, dt, tally);
}

} // namespace mw::contact
