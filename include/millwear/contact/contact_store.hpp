#pragma once
/// \file
/// The contact history of one rank: the state of every live ball-ball contact (its pair's slot,
/// neighbor::PairSlots) and of every live ball-wall contact (a record by ball and wall slot);
/// the widening of those states into rank-independent history entries at a rebuild, and the
/// lookup that puts the entries back onto the new pair list.
#include "millwear/core/pod_array.hpp"
#include "millwear/core/scratch.hpp"
#include "millwear/neighbor/pair_slots.hpp"
#include "millwear/neighbor/verlet_list.hpp"
#include "millwear/particles/store.hpp"

#include <cstdint>
#include <vector>

namespace mw::contact {

/// A live ball-wall contact: found again at the next step by (ball, slot), the slot being the
/// wall's history key (geometry::WallContact::slot: for a mesh, the smooth surface the contact is
/// on), so that its spring and its collision event survive other contacts of the ball coming and
/// going; a contact with no record of its slot is a new collision event, and a record whose slot
/// is not found again ends one (the spectra).
struct WallRecord {
    LocalIndex ball;
    int slot;
    ContactState state;
};

class ContactStore {
public:
    // ---- ball-ball contacts ---------------------------------------------------------------
    /// Aligned with the pair list: whether each pair touches, and the entry of its live contact
    /// (about 0.3 B a pair). The pairs that do not touch (three quarters of the listed ones) cost
    /// no state at all.
    neighbor::PairSlots& slots() noexcept { return slots_; }
    const neighbor::PairSlots& slots() const noexcept { return slots_; }
    /// The state of the contact in entry s.
    ContactState& state(std::int32_t s) noexcept { return states_[static_cast<std::size_t>(s)]; }
    const ContactState& state(std::int32_t s) const noexcept {
        return states_[static_cast<std::size_t>(s)];
    }

    /// A collision event at listed pair k, within a sweep of the slots: the contact ends when the
    /// pair is live (on_end(state) with its last state, then its entry is cleared and, unless the
    /// last rebuild numbered it for the pair, freed), else it begins (in the pair's numbered entry
    /// or a free or new one).
    template <class F> void event(std::size_t k, F&& on_end) {
        if (slots_.live(k)) {
            bool reusable = false;
            const std::int32_t s = slots_.end(k, reusable);
            ContactState& st = state(s);
            on_end(st);
            st = ContactState{};
            if (reusable) free_.push_back(s); // a numbered slot stays the pair's
            return;
        }
        if (slots_.begin(k) >= 0) return;
        std::int32_t s;
        if (free_.empty()) {
            s = static_cast<std::int32_t>(states_.size());
            states_.push_back(ContactState{});
        } else {
            s = free_.back();
            free_.pop_back();
        }
        slots_.take(k, s);
    }

    // ---- ball-wall contacts ---------------------------------------------------------------
    /// The records of the last step, sorted by ball, then slot.
    const std::vector<WallRecord>& wall_records() const noexcept { return wall_prev_; }
    /// The records a wall loop writes (in ball order), cleared.
    std::vector<WallRecord>& begin_wall_records() {
        wall_next_.clear();
        return wall_next_;
    }
    /// Those records become the step's: each ball's sorted by slot (the state does not depend
    /// on the order the walls were queried in).
    void end_wall_records();

    // ---- history ---------------------------------------------------------------------------
    /// Live contacts (ball-ball and ball-wall).
    std::size_t n_live() const noexcept {
        return states_.size() - free_.size() + wall_prev_.size();
    }
    /// Calls f(owner, partner, state) for each live contact in rank-independent form: the
    /// ball-ball contacts in pair order ((owner, partner) = the pair's ids, the smaller first, as
    /// the pair list orders them), then the wall records (the ball's id, the wall's partner code).
    template <class F>
    void for_each_history(const neighbor::PairList& pairs, const ParticleStore& p, F&& f) const {
        slots_.for_each_live([&](std::size_t k, std::int32_t s) {
            f(p.id[static_cast<std::size_t>(pairs.a[k])],
              p.id[static_cast<std::size_t>(pairs.b[k])], state(s));
        });
        for (const auto& w : wall_prev_) {
            const HistoryEntry h = wall_entry(w, p);
            f(h.owner, h.partner, h.state);
        }
    }
    /// A wall record in rank-independent form.
    static HistoryEntry wall_entry(const WallRecord& w, const ParticleStore& p) noexcept {
        return {static_cast<HistoryId>(p.id[static_cast<std::size_t>(w.ball)]),
                static_cast<HistoryId>(wall_partner(w.slot)), w.state};
    }

    /// The live contacts as history entries, for a rebuild: the states are widened in place
    /// (no copy), each live pair writes its ids into its entry, and the wall records are
    /// appended. The store holds no valid contacts afterwards (clear() it).
    HistoryList widen(const neighbor::PairList& pairs, const ParticleStore& p);
    /// No contacts (capacities kept).
    void clear() {
        wall_prev_.clear();
        states_.clear();
        free_.clear();
    }
    /// The entries of `hist` onto the pairs of `pairs` (built over the local particles of `p`,
    /// whose owned ids the entries' owners are) and into the wall records, in O(entries); an
    /// entry of no listed pair is dropped. The lookup's temporaries are taken from `a` and `b`.
    void restore(HistoryList hist, const neighbor::PairList& pairs, const ParticleStore& p,
                 Scratch& a, Scratch& b);

    std::size_t memory_bytes() const noexcept {
        return slots_.bytes() + states_.bytes() + free_.capacity() * sizeof(std::int32_t) +
               (wall_prev_.capacity() + wall_next_.capacity()) * sizeof(WallRecord);
    }

private:
    neighbor::PairSlots slots_;
    /// The live ball-ball states in no particular order: slots_ holds each pair's entry, and the
    /// pair's ids are the contact's (so an entry carries none: 32 B, not the 40 B of a
    /// HistoryEntry). A rebuild numbers the live contacts in pair order, and each keeps its entry
    /// until the next rebuild; a contact that begins at another pair takes an entry from free_
    /// (or a new one) and leaves it there when it ends. widen() and restore() turn the array into
    /// the history and back in place: no second copy.
    PodArray<ContactState> states_;
    std::vector<std::int32_t> free_;
    std::vector<WallRecord> wall_prev_, wall_next_; ///< sorted by ball
};

} // namespace mw::contact
