// PairSlots (include/millwear/neighbor/pair_slots.hpp): the slot of each listed pair's live
// contact. Driven as the engine's pair loop drives it (a rebuild numbers the live pairs, then
// sweeps begin and end contacts and look up the touching pairs) against a plain map of pair ->
// slot; over many rebuilds and sweeps it must give the same slot for every live pair, keep a
// numbered slot for its pair, and give a slot back only when another pair may take it.
#include "millwear/neighbor/pair_slots.hpp"

#include <catch2/catch.hpp>

#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <vector>

using mw::neighbor::PairSlots;

namespace {

/// The engine's side: the contact entries, free entries, and the model.
struct Model {
    std::map<std::size_t, std::int32_t> slot_of; ///< live pair -> slot
    std::set<std::int32_t> reserved;             ///< numbered slots (whether live or not)
    std::vector<std::int32_t> free_slots;
    std::int32_t n_slots = 0;
};

/// A rebuild over n pairs: every live pair of the model (those below n) is numbered in
/// ascending order, as rebuild_with() does.
void rebuild(PairSlots& ps, Model& m, std::size_t n) {
    std::map<std::size_t, std::int32_t> next;
    ps.reset(n);
    std::int32_t live = 0;
    for (const auto& [k, s] : m.slot_of) {
        if (k >= n) continue;
        ps.number(k);
        next[k] = live++;
    }
    ps.finish_numbering();
    m.slot_of = next;
    m.reserved.clear();
    for (const auto& [k, s] : next) m.reserved.insert(s);
    m.free_slots.clear();
    m.n_slots = live;
}

} // namespace

TEST_CASE("pair slots follow a random history of contacts over rebuilds and sweeps",
          "[pair_slots]") {
    std::mt19937_64 rng(12345);
    PairSlots ps;
    Model m;
    for (int cycle = 0; cycle < 40; ++cycle) {
        // sizes across one 64-bit word, a few words, and many
        const std::size_t n = cycle % 4 == 0 ? 1 + rng() % 70 : 100 + rng() % 3000;
        rebuild(ps, m, n);
        REQUIRE(ps.size() == n);
        REQUIRE(ps.numbered() == static_cast<std::int32_t>(m.slot_of.size()));
        for (int sweep = 0; sweep < 6; ++sweep) {
            // each pair touches now with a probability that varies by cycle; the events and
            // the lanes come in batches, events first, as in Engine::pair_loop
            const double p_touch = 0.1 + 0.2 * (cycle % 4);
            std::vector<char> touching(n);
            for (std::size_t k = 0; k < n; ++k)
                touching[k] = std::uniform_real_distribution<>(0, 1)(rng) < p_touch;
            ps.sweep_begin();
            const std::size_t batch = 1 + rng() % 40;
            for (std::size_t k0 = 0; k0 < n; k0 += batch) {
                const std::size_t k1 = std::min(n, k0 + batch);
                for (std::size_t k = k0; k < k1; ++k) {
                    const bool was = m.slot_of.count(k) > 0;
                    REQUIRE(ps.live(k) == was);
                    if (touching[k] == was) continue;
                    if (was) { // ends
                        bool reusable = true;
                        const std::int32_t s = ps.end(k, reusable);
                        REQUIRE(s == m.slot_of[k]);
                        REQUIRE(reusable == (m.reserved.count(s) == 0));
                        if (reusable) m.free_slots.push_back(s);
                        m.slot_of.erase(k);
                    } else { // begins
                        std::int32_t s = ps.begin(k);
                        if (s < 0) {
                            if (m.free_slots.empty()) {
                                s = m.n_slots++;
                            } else {
                                s = m.free_slots.back();
                                m.free_slots.pop_back();
                            }
                            ps.take(k, s);
                        } else {
                            REQUIRE(m.reserved.count(s) == 1);
                        }
                        m.slot_of[k] = s;
                    }
                    REQUIRE(ps.live(k) == touching[k]);
                }
                for (std::size_t k = k0; k < k1; ++k)
                    if (touching[k]) REQUIRE(ps.lane_slot(k) == m.slot_of[k]);
            }
            ps.sweep_end();
            // outside a sweep: every live pair's slot, and each slot held by one pair only
            std::set<std::int32_t> seen;
            std::size_t live = 0;
            ps.for_each_live([&](std::size_t k, std::int32_t s) {
                REQUIRE(m.slot_of.count(k) == 1);
                REQUIRE(s == m.slot_of[k]);
                REQUIRE(ps.slot(k) == s);
                REQUIRE(seen.insert(s).second);
                ++live;
            });
            REQUIRE(live == m.slot_of.size());
        }
    }
}

TEST_CASE("pair slots: a numbered pair keeps its slot while apart, until the next rebuild",
          "[pair_slots]") {
    PairSlots ps;
    ps.reset(200);
    for (std::size_t k : {3u, 64u, 65u, 130u}) ps.number(k);
    ps.finish_numbering();
    REQUIRE(ps.numbered() == 4);
    REQUIRE(ps.slot(3) == 0);
    REQUIRE(ps.slot(64) == 1);
    REQUIRE(ps.slot(65) == 2);
    REQUIRE(ps.slot(130) == 3);
    ps.sweep_begin();
    bool reusable = true;
    REQUIRE(ps.end(65, reusable) == 2);
    REQUIRE_FALSE(reusable);
    REQUIRE(ps.begin(100) == -1); // not numbered: the caller gives it a slot
    ps.take(100, 4);
    REQUIRE(ps.lane_slot(100) == 4);
    ps.sweep_end();
    REQUIRE_FALSE(ps.live(65));
    REQUIRE(ps.others() == 1);
    ps.sweep_begin();
    REQUIRE(ps.begin(65) == 2); // its own slot again
    REQUIRE(ps.lane_slot(65) == 2);
    REQUIRE(ps.end(100, reusable) == 4);
    REQUIRE(reusable);
    ps.sweep_end();
    REQUIRE(ps.others() == 0);
    REQUIRE(ps.live(65));
    REQUIRE_FALSE(ps.live(100));
}
