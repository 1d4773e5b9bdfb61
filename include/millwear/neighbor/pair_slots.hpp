#pragma once
/// \file
/// Which entry of an engine's contact array belongs to each listed pair, in about a third of a
/// byte a pair instead of a 4-byte index (docs/performance.md §5).
///
/// Three quarters of the listed pairs do not touch, and most contacts that do were already live
/// at the last rebuild. So a rebuild numbers its live pairs in pair order (slot 0, 1, ... in
/// ascending k), and a pair's numbered slot is the count of numbered pairs before it: one bit a
/// pair and a 32-bit count every 64 pairs. A numbered slot stays reserved for its pair until the
/// next rebuild, also while the two balls are apart. The contacts that begin at a pair that was
/// not numbered (a fraction of the live ones, between two rebuilds) are kept with their slots in
/// a short list in pair order, which the pair loop walks with its scan. A second bit a pair says
/// whether the pair touches now: that is what the scan reads for every listed pair.
#include "millwear/core/pod_array.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace mw::neighbor {

class PairSlots {
public:
    /// n pairs, none live and none numbered, and no others.
    void reset(std::size_t n) {
        assert(n < (std::size_t{1} << 32) && !in_sweep_);
        n_ = n;
        const std::size_t words = (n + 63) / 64;
        live_.resize(words);
        numbered_.resize(words);
        base_.resize(words + 1);
        live_.release_tail();
        numbered_.release_tail();
        base_.release_tail();
        std::fill(live_.begin(), live_.end(), 0);
        std::fill(numbered_.begin(), numbered_.end(), 0);
        std::fill(base_.begin(), base_.end(), 0);
        others_.clear();
        added_.clear();
    }

    /// At a rebuild, for pairs in ascending order: pair k is live and takes the next numbered slot
    /// (the first call slot 0). finish_numbering() afterwards.
    void number(std::size_t k) noexcept {
        numbered_[k >> 6] |= bit(k);
        live_[k >> 6] |= bit(k);
    }
    /// The counts of numbered pairs before each word, once number() has been called for all.
    void finish_numbering() noexcept {
        std::int32_t c = 0;
        for (std::size_t w = 0; w < numbered_.size(); ++w) {
            base_[w] = c;
            c += popcount(numbered_[w]);
        }
        base_[numbered_.size()] = c;
    }
    /// Numbered pairs (the slots 0 .. numbered() - 1 are theirs).
    std::int32_t numbered() const noexcept { return base_.empty() ? 0 : base_.back(); }
    /// Live pairs that were not numbered (outside a sweep).
    std::size_t others() const noexcept { return others_.size(); }

    std::size_t size() const noexcept { return n_; }
    bool live(std::size_t k) const noexcept { return (live_[k >> 6] >> (k & 63)) & 1u; }
    /// The live bits, bit k % 64 of word k / 64 (for a scan over all pairs).
    const std::uint64_t* live_words() const noexcept { return live_.data(); }

    /// The slot of a live pair (outside a sweep: a binary search for a pair not numbered).
    std::int32_t slot(std::size_t k) const noexcept {
        if (const std::int32_t s = numbered_slot(k); s >= 0) return s;
        const auto it = std::lower_bound(others_.begin(), others_.end(), key(k),
                                         [](const Other& o, std::uint32_t kk) { return o.k < kk; });
        return it != others_.end() && it->k == key(k) ? it->s : -1;
    }
    /// Calls f(k, slot) for each live pair, in ascending k (outside a sweep).
    template <class F> void for_each_live(F&& f) const {
        std::size_t c = 0;
        for (std::size_t w = 0; w < live_.size(); ++w)
            for (std::uint64_t bits = live_[w]; bits != 0; bits &= bits - 1) {
                const std::size_t k = 64 * w + static_cast<std::size_t>(std::countr_zero(bits));
                std::int32_t s = numbered_slot(k);
                if (s < 0) {
                    while (others_[c].k < key(k)) ++c;
                    s = others_[c].s;
                }
                f(k, s);
            }
    }

    // ---- a sweep: the pair loop visits the pairs once each, in ascending k -------------------
    // Two streams of calls, each in ascending k: the events (begin, take, end) and the lanes
    // (lane_slot). A pair that was not numbered is found by a cursor of each stream, not by a
    // search.
    void sweep_begin() noexcept {
        assert(!in_sweep_);
        in_sweep_ = true;
        ev_cursor_ = lane_cursor_ = added_cursor_ = 0;
        ended_ = 0;
    }
    /// A contact begins at pair k (not live): k is live from now. Returns its reserved slot, or -1
    /// when it has none (then the caller gives it one with take()).
    std::int32_t begin(std::size_t k) noexcept {
        live_[k >> 6] |= bit(k);
        return numbered_slot(k);
    }
    /// Slot s for pair k, which begin() returned -1 for.
    void take(std::size_t k, std::int32_t s) {
        assert(added_.empty() || added_.back().k < key(k));
        added_.push_back({key(k), s});
    }
    /// The contact of pair k (live) ends: k is not live from now. Returns its slot; `reusable`
    /// says whether another pair may take the slot (one that take() gave), or it stays reserved
    /// for k (a numbered slot).
    std::int32_t end(std::size_t k, bool& reusable) noexcept {
        live_[k >> 6] &= ~bit(k);
        if (const std::int32_t s = numbered_slot(k); s >= 0) {
            reusable = false;
            return s;
        }
        reusable = true;
        while (others_[ev_cursor_].k < key(k)) ++ev_cursor_;
        Other& o = others_[ev_cursor_];
        const std::int32_t s = o.s;
        o.s = -1; // dropped at sweep_end()
        ++ended_;
        return s;
    }
    /// The slot of live pair k, a lane of the sweep.
    std::int32_t lane_slot(std::size_t k) noexcept {
        if (const std::int32_t s = numbered_slot(k); s >= 0) return s;
        const std::uint32_t kk = key(k);
        while (lane_cursor_ < others_.size() && others_[lane_cursor_].k < kk) ++lane_cursor_;
        if (lane_cursor_ < others_.size() && others_[lane_cursor_].k == kk &&
            others_[lane_cursor_].s >= 0)
            return others_[lane_cursor_].s;
        while (added_[added_cursor_].k < kk) ++added_cursor_;
        return added_[added_cursor_].s;
    }
    /// The pairs begun in the sweep join the others, and those that ended leave them.
    void sweep_end() {
        assert(in_sweep_);
        in_sweep_ = false;
        if (ended_ > 0)
            others_.erase(std::remove_if(others_.begin(), others_.end(),
                                         [](const Other& o) { return o.s < 0; }),
                          others_.end());
        if (added_.empty()) return;
        const std::size_t n_old = others_.size();
        others_.resize(n_old + added_.size());
        // merge from the back, in place
        std::size_t i = n_old, j = added_.size(), out = others_.size();
        while (j > 0) {
            if (i > 0 && others_[i - 1].k > added_[j - 1].k)
                others_[--out] = others_[--i];
            else
                others_[--out] = added_[--j];
        }
        added_.clear();
    }

    /// Heap and mapped bytes held.
    std::size_t bytes() const noexcept {
        return live_.bytes() + numbered_.bytes() + base_.bytes() +
               (others_.capacity() + added_.capacity()) * sizeof(Other);
    }

private:
    struct Other {
        std::uint32_t k; ///< the pair
        std::int32_t s;  ///< its slot; -1: ended in this sweep
    };
    static constexpr std::uint64_t bit(std::size_t k) noexcept {
        return std::uint64_t{1} << (k & 63);
    }
    static constexpr std::uint32_t key(std::size_t k) noexcept {
        return static_cast<std::uint32_t>(k);
    }
    /// Bits set in x, inline (the x86-64 baseline has no popcnt instruction: std::popcount is
    /// a library call there).
    static constexpr std::int32_t popcount(std::uint64_t x) noexcept {
        x = x - ((x >> 1) & 0x5555555555555555ull);
        x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
        x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
        return static_cast<std::int32_t>((x * 0x0101010101010101ull) >> 56);
    }
    /// The numbered slot of pair k, or -1 when the last rebuild did not number it.
    std::int32_t numbered_slot(std::size_t k) const noexcept {
        const std::uint64_t w = numbered_[k >> 6];
        if (((w >> (k & 63)) & 1u) == 0) return -1;
        return base_[k >> 6] + popcount(w & (bit(k) - 1));
    }

    std::size_t n_ = 0;
    PodArray<std::uint64_t> live_, numbered_;
    PodArray<std::int32_t> base_; ///< numbered pairs before word w; the last: all of them
    std::vector<Other> others_;   ///< the live pairs not numbered, ascending k
    std::vector<Other> added_;    ///< those begun in this sweep, ascending k
    std::size_t ev_cursor_ = 0, lane_cursor_ = 0, added_cursor_ = 0, ended_ = 0;
    bool in_sweep_ = false;
};

} // namespace mw::neighbor
