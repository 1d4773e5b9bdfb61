#include "millwear/contact/contact_store.hpp"

#include <algorithm>
#include <limits>
#include <span>
#include <utility>

namespace mw::contact {

void ContactStore::end_wall_records() {
    for (std::size_t b0 = 0; b0 < wall_next_.size();) {
        std::size_t b1 = b0 + 1;
        for (; b1 < wall_next_.size() && wall_next_[b1].ball == wall_next_[b0].ball; ++b1) {
            for (std::size_t w = b1; w > b0 && wall_next_[w - 1].slot > wall_next_[w].slot; --w)
                std::swap(wall_next_[w - 1], wall_next_[w]);
        }
        b0 = b1;
    }
    wall_prev_.swap(wall_next_);
}

HistoryList ContactStore::widen(const neighbor::PairList& pairs, const ParticleStore& p) {
    // The live contacts leave states_ without a copy: its entries are widened in place into
    // history entries (a mapped array grows without a copy), then each listed pair writes its
    // ids into its contact's entry (no map from entry to pair beside them: 4 B per contact at
    // the peak of a landing charge). A freed entry has no live pair; it keeps owner -1 and is
    // dropped, with the wall records appended in the same form.
    HistoryList hist =
        std::move(states_).widen_into<HistoryEntry>([](std::size_t, const ContactState& st) {
            return HistoryEntry{-1, -1, st};
        });
    slots_.for_each_live([&](std::size_t k, std::int32_t s) {
        HistoryEntry& h = hist[static_cast<std::size_t>(s)];
        h.owner = static_cast<HistoryId>(p.id[static_cast<std::size_t>(pairs.a[k])]);
        h.partner = static_cast<HistoryId>(p.id[static_cast<std::size_t>(pairs.b[k])]);
    });
    hist.erase(
        std::remove_if(hist.begin(), hist.end(), [](const HistoryEntry& h) { return h.owner < 0; }),
        hist.end());
    // restore() leaves room for the wall records; more room only when it is short (an exact
    // reserve would copy the whole array again at the next rebuild)
    const std::size_t need = hist.size() + wall_prev_.size();
    if (need > hist.capacity()) hist.reserve(need + need / 8);
    for (const auto& w : wall_prev_) hist.push_back(wall_entry(w, p));
    return hist;
}

void ContactStore::restore(HistoryList hist, const neighbor::PairList& pairs,
                           const ParticleStore& p, Scratch& in_a, Scratch& in_b) {
    clear();
    // Each entry's owner id becomes its owner's local index (-1: not owned here, which cannot
    // be), through a dense map of the owned ids over their range (on many ranks a slab's ids are
    // a part of 0..N-1). Ball-ball partners are then found through a per-owner list that each
    // new pair (owner a, partner b) scans.
    const std::size_t n_owned = p.n_owned;
    {
        StoreId id_lo = std::numeric_limits<StoreId>::max(), id_hi = -1;
        for (std::size_t i = 0; i < n_owned; ++i) {
            id_lo = std::min(id_lo, p.id[i]);
            id_hi = std::max(id_hi, p.id[i]);
        }
        const std::span<std::int32_t> local_of_id =
            in_a.take<std::int32_t>(n_owned > 0 ? static_cast<std::size_t>(id_hi - id_lo) + 1 : 0);
        std::fill(local_of_id.begin(), local_of_id.end(), -1);
        for (std::size_t i = 0; i < n_owned; ++i)
            local_of_id[static_cast<std::size_t>(p.id[i] - id_lo)] = static_cast<std::int32_t>(i);
        for (HistoryEntry& h : hist)
            h.owner = h.owner >= id_lo && h.owner <= id_hi
                          ? local_of_id[static_cast<std::size_t>(h.owner - id_lo)]
                          : -1;
    }
    // wall entries to the end, then into wall_prev_ (sorted by ball, then slot)
    const auto wall_begin = std::partition(hist.begin(), hist.end(), [](const HistoryEntry& h) {
        return !is_wall_partner(h.partner);
    });
    for (auto it = wall_begin; it != hist.end(); ++it)
        if (it->owner >= 0)
            wall_prev_.push_back({it->owner, wall_of_partner(it->partner), it->state});
    std::sort(wall_prev_.begin(), wall_prev_.end(), [](const auto& x, const auto& y) {
        return x.ball != y.ball ? x.ball < y.ball : x.slot < y.slot;
    });
    hist.erase(wall_begin, hist.end());

    // ball-ball entries: per-owner rows (counting sort by the owner's local index). The counts
    // go to row[o + 2], so that after the prefix sum row[o + 1] is owner o's start and the fill
    // advances it to o's end: row[o] is then o's start (no cursor or owner array beside it).
    const std::size_t n_hist = hist.size();
    const std::span<std::int32_t> row = in_b.take<std::int32_t>(n_owned + 2);
    const std::span<std::int32_t> entry = in_b.take<std::int32_t>(n_hist);
    std::fill(row.begin(), row.end(), 0);
    for (std::size_t e = 0; e < n_hist; ++e)
        if (const std::int32_t o = hist[e].owner; o >= 0) ++row[static_cast<std::size_t>(o) + 2];
    for (std::size_t i = 0; i + 1 < row.size(); ++i) row[i + 1] += row[i];
    for (std::size_t e = 0; e < n_hist; ++e)
        if (const std::int32_t o = hist[e].owner; o >= 0)
            entry[static_cast<std::size_t>(row[static_cast<std::size_t>(o) + 1]++)] =
                static_cast<std::int32_t>(e);
    // Each pair takes its entry. An entry's owner has done its work once the rows are built: a
    // taken entry's owner becomes -2 - (its place in pair order), which also keeps a second pair
    // from taking it (every owner is >= 0 until then), and gives the permutation below its
    // targets (no array of targets beside the entries: 4 B per contact).
    slots_.reset(pairs.size());
    std::int32_t live = 0;
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const auto a = static_cast<std::size_t>(pairs.a[k]);
        const GlobalId partner = p.id[static_cast<std::size_t>(pairs.b[k])];
        for (std::int32_t q = row[a]; q < row[a + 1]; ++q) {
            HistoryEntry& h = hist[static_cast<std::size_t>(entry[static_cast<std::size_t>(q)])];
            if (h.partner == partner && h.owner >= 0) {
                h.owner = -2 - live++;
                slots_.number(k); // ascending k: its slot is the entry's new place
                break;
            }
        }
    }
    slots_.finish_numbering();
    // entries of no listed pair (none in a run: a touching pair is always listed) go last,
    // those of an owner that is not here (-1) with them
    std::int32_t next = live;
    for (auto& h : hist)
        if (h.owner >= -1) h.owner = -2 - next++;
    // The rows have done their work: `entry` now holds each entry's place, a compact array, so
    // that each step of a cycle knows the next before the entry it moves arrives (read from the
    // entries, the steps wait on each other: the lookup took 1.7 times as long).
    const std::span<std::int32_t> target = entry;
    for (std::size_t e = 0; e < n_hist; ++e) target[e] = -2 - hist[e].owner;
    for (std::size_t e = 0; e < n_hist; ++e) // apply the permutation in place, cycle by cycle
        while (target[e] != static_cast<std::int32_t>(e)) {
            const auto to = static_cast<std::size_t>(target[e]);
            std::swap(hist[e], hist[to]);
            std::swap(target[e], target[to]);
        }
    hist.resize(static_cast<std::size_t>(live));
    // Room for the contacts that begin before the next rebuild (1/8 of the live ones) and for
    // the wall records widen() appends. The array is a PodArray: room is address space until a
    // contact is written there, and it grows without a copy. Its pages past the narrowed states
    // stay mapped: the next rebuild widens into them again (given back, every rebuild faulted
    // them in anew: 5 % of a Lethabo step).
    hist.reserve(static_cast<std::size_t>(live) + static_cast<std::size_t>(live) / 8 +
                 2 * wall_prev_.size());
    states_ = std::move(hist).narrow_into<ContactState>(
        [](std::size_t, const HistoryEntry& h) { return h.state; });
}

} // namespace mw::contact
