#pragma once
/// \file
/// What a run books while it steps: energy totals by contact kind, per-facet energies, lifter
/// forces by angle, collision-event spectra, torque. Everything here is rank-local; reduce() sums
/// it over ranks for output. Optional records cost nothing unless Bookkeeping asks for them
/// (decided at set-up, docs/architecture.md §6).
#include "millwear/contact/coef_table.hpp"
#include "millwear/core/types.hpp"
#include "millwear/geometry/wall_contact.hpp"

#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

namespace mw::sim {

/// Which optional records a run keeps.
struct Bookkeeping {
    bool facet_energies = true; ///< impact / abrasion energy per facet (and so per cell)
    /// Impact / abrasion energy per ball, fields of the store (output.ball_energies): only for
    /// /particles/final; the ball wear per size class is booked per class (ball_classes).
    bool ball_energies = false;
    /// Ball size classes [m] (the charge's diameters): impact / abrasion energy summed per class
    /// (ball wear, App. L), each ball booked on the class of the nearest diameter. Empty: none.
    std::vector<Real> ball_classes;
    bool lifter_forces = true; ///< force on each lifter per 1 degree of its angle
    bool spectra = true;       ///< collision-event impact energy spectra
    int spectra_bins = 60;     ///< log bins between spectra_e_min and spectra_e_max
    Real spectra_e_min = 1e-9; ///< [J]
    Real spectra_e_max = 10.0; ///< [J]
};

/// Contact kinds for the energy totals: ball-ball, then one per geometry::WallKind.
inline constexpr int n_contact_kinds = 7;
inline constexpr int kind_ball_ball = 0;
inline int kind_index(geometry::WallKind k) noexcept {
    return 1 + static_cast<int>(k);
}
inline constexpr const char* kind_names[n_contact_kinds] = {
    "ball_ball",        "ball_shell", "ball_end_wall", "ball_lifter",
    "ball_static_mesh", "ball_plane", "ball_mesh"};

/// Log-binned histogram with under- and overflow, so that its total equals the events added.
struct Spectrum {
    std::vector<std::int64_t> counts; ///< [bins]
    std::vector<Real> energy;         ///< summed event energy per bin [J]
    std::int64_t underflow = 0, overflow = 0;
    Real log_min = 0, inv_dlog = 0;

    void init(int bins, Real e_min, Real e_max) {
        counts.assign(static_cast<std::size_t>(bins), 0);
        energy.assign(static_cast<std::size_t>(bins), 0.0);
        log_min = std::log(e_min);
        inv_dlog = bins / (std::log(e_max) - log_min);
        underflow = overflow = 0;
    }
    void add(Real e) noexcept {
        if (counts.empty()) return;
        if (!(e > 0)) {
            ++underflow;
            return;
        }
        const Real x = (std::log(e) - log_min) * inv_dlog;
        if (x < 0) {
            ++underflow;
        } else if (x >= static_cast<Real>(counts.size())) {
            ++overflow;
        } else {
            const auto b = static_cast<std::size_t>(x);
            ++counts[b];
            energy[b] += e;
        }
    }
    std::int64_t total() const noexcept {
        std::int64_t t = underflow + overflow;
        for (auto c : counts) t += c;
        return t;
    }
};

/// Which layout a packed ledger row has (checkpoint format versions, src/sim/checkpoint.cpp).
struct PackedLayout {
    /// With the ball wear per size class at the end (format version 5 on).
    bool ball_sums = true;
    /// Ledger::quadrature by contact kind (version 7 on). Before it, one value in its place: the
    /// tangential springs' work with the quadrature remainder, a term the energy balance no longer
    /// has (not read: the quadrature counts from the resume).
    bool quadrature_by_kind = true;
};

struct Ledger {
    // ---- always on (the energy balance and power need them) -------------------------------
    std::array<Real, n_contact_kinds> impact{};   ///< impact energy by contact kind, whole run [J]
    std::array<Real, n_contact_kinds> abrasion{}; ///< abrasion energy by contact kind [J]
    Real drive_work = 0; ///< work of the moving walls on the balls, whole run [J]
    /// Quadrature remainder by contact kind, whole run [J] (<= 0: the sum of ContactResult::
    /// d_quadrature, what the quadrature gave the dissipation below 0); a term of the energy
    /// balance, never booked on facets or balls.
    std::array<Real, n_contact_kinds> quadrature{};
    Real torque_now = 0; ///< drive torque of the last step (rank-local part) [N m]

    // ---- recording window only -----------------------------------------------------------
    std::array<Real, n_contact_kinds> rec_impact{};   ///< as impact, recorded window only [J]
    std::array<Real, n_contact_kinds> rec_abrasion{}; ///< [J]
    Real rec_drive_work = 0;                          ///< [J]
    Real rec_torque_time = 0; ///< integral of the drive torque over the window [N m s]
    Real rec_time = 0;        ///< length of the window [s]
    std::int64_t rec_steps = 0;
    std::vector<Real> facet_impact, facet_abrasion; ///< [n_facets] [J]
    // lifter forces: per lifter, per 1-degree bin of the lifter's centre angle
    int n_lifters = 0;
    std::vector<Real> lifter_fn_sum, lifter_ft_sum; ///< [n_lifters * 360] sum over steps [N]
    std::vector<std::int64_t> lifter_samples;       ///< [n_lifters * 360] steps in each bin
    /// [n_lifters * 360] ball contacts summed over the steps in each bin: force sum / contacts is
    /// the mean force per contact of the thesis' (5.5)
    std::vector<std::int64_t> lifter_contacts;
    std::vector<std::int64_t> lifter_contacts_now; ///< [n_lifters] this step (rank-local)
    /// [n_lifters] this step (rank-local): the lab-frame x and y force sums during the contact
    /// loop, then its normal and tangential components
    std::vector<Real> lifter_fn_now, lifter_ft_now;
    // collision-event spectra (events that ended inside the window)
    Spectrum spectrum_ball_ball, spectrum_ball_wall;
    std::int64_t events_ball_ball = 0, events_ball_wall = 0;
    /// [ball classes] impact / abrasion energy of the balls of each size class (Bookkeeping::
    /// ball_classes), summed over all the run's record windows (reset_window() keeps them) [J]
    std::vector<Real> ball_impact, ball_abrasion;

    /// Calls f(x) with a reference to each value of the packed layout, in its order (arrays,
    /// vectors and scalars, counts included), in the layout `lay` (PackedLayout). One order for
    /// packed_size(), pack(), pack_range() and unpack(). `Self` is Ledger or const Ledger.
    template <class Self, class F> static void visit_packed(Self& L, PackedLayout lay, F&& f) {
        const auto all = [&f](auto& c) {
            for (auto& x : c) f(x);
        };
        all(L.impact);
        all(L.abrasion);
        f(L.drive_work);
        if (lay.quadrature_by_kind) {
            all(L.quadrature);
        } else {
            Real spring_work = 0; // not read
            f(spring_work);
        }
        f(L.torque_now);
        all(L.rec_impact);
        all(L.rec_abrasion);
        f(L.rec_drive_work);
        f(L.rec_torque_time);
        f(L.rec_time);
        f(L.rec_steps);
        all(L.facet_impact);
        all(L.facet_abrasion);
        all(L.lifter_fn_sum);
        all(L.lifter_ft_sum);
        all(L.lifter_samples);
        all(L.lifter_contacts);
        for (auto* sp : {&L.spectrum_ball_ball, &L.spectrum_ball_wall}) {
            all(sp->counts);
            all(sp->energy);
            f(sp->underflow);
            f(sp->overflow);
        }
        f(L.events_ball_ball);
        f(L.events_ball_wall);
        if (lay.ball_sums) {
            all(L.ball_impact);
            all(L.ball_abrasion);
        }
    }
    /// Length of pack(), without building it (`lay`: as visit_packed()).
    std::size_t packed_size(PackedLayout lay = {}) const {
        std::size_t n = 0;
        visit_packed(*this, lay, [&n](const auto&) { ++n; });
        return n;
    }
    /// Everything in one flat array (checkpoints): counts travel as doubles (exact below 2^53).
    std::vector<Real> pack() const {
        std::vector<Real> v;
        v.reserve(packed_size()); // one allocation (growing by doubling held up to 3x its size)
        visit_packed(*this, {}, [&v](const auto& x) { v.push_back(static_cast<Real>(x)); });
        return v;
    }
    /// Values [first, first + out.size()) of pack() into `out`, without the whole array (a
    /// checkpoint writes the 1.2 MB of Lethabo's ledger in blocks: docs/performance.md §5).
    void pack_range(std::size_t first, std::span<Real> out) const {
        std::size_t k = 0;
        visit_packed(*this, {}, [&](const auto& x) {
            if (k >= first && k - first < out.size()) out[k - first] = static_cast<Real>(x);
            ++k;
        });
    }
    /// Inverse of pack() for a ledger initialised with the same Bookkeeping and sizes, of a row
    /// in layout `lay`: what the layout lacks is zeroed (clear_missing()). Returns false if the
    /// sizes do not match.
    bool unpack(std::span<const Real> v, PackedLayout lay = {}) {
        if (v.size() != packed_size(lay)) return false;
        clear_missing(lay);
        std::size_t k = 0;
        visit_packed(*this, lay,
                     [&v, &k](auto& x) { x = static_cast<std::decay_t<decltype(x)>>(v[k++]); });
        return true;
    }

    /// Values [first, first + v.size()) of the packed layout `lay` from `v` (a checkpoint's row
    /// read in blocks: the inverse of pack_range()). The call with first == 0 zeroes what the
    /// layout lacks (as unpack()). Returns false if the values run past packed_size(lay).
    bool unpack_range(std::size_t first, std::span<const Real> v, PackedLayout lay = {}) {
        if (first == 0) clear_missing(lay);
        std::size_t k = 0;
        visit_packed(*this, lay, [&](auto& x) {
            if (k >= first && k - first < v.size())
                x = static_cast<std::decay_t<decltype(x)>>(v[k - first]);
            ++k;
        });
        return first + v.size() <= k;
    }
    /// Zeroes the records that a row of layout `lay` does not hold.
    void clear_missing(PackedLayout lay) {
        if (!lay.ball_sums) {
            std::fill(ball_impact.begin(), ball_impact.end(), 0.0);
            std::fill(ball_abrasion.begin(), ball_abrasion.end(), 0.0);
        }
        if (!lay.quadrature_by_kind) quadrature.fill(0.0);
    }

    /// Calls f(mine, theirs) for each rank-additive record (energies, forces, counts: arrays,
    /// vectors and scalars) of this ledger and of `o`; the records every rank holds identically
    /// (window length, steps, lifter bin samples) are not visited.
    template <class F> void zip_additive(const Ledger& o, F&& f) {
        f(impact, o.impact);
        f(abrasion, o.abrasion);
        f(drive_work, o.drive_work);
        f(quadrature, o.quadrature);
        f(torque_now, o.torque_now);
        f(rec_impact, o.rec_impact);
        f(rec_abrasion, o.rec_abrasion);
        f(rec_drive_work, o.rec_drive_work);
        f(rec_torque_time, o.rec_torque_time);
        f(facet_impact, o.facet_impact);
        f(facet_abrasion, o.facet_abrasion);
        f(lifter_fn_sum, o.lifter_fn_sum);
        f(lifter_ft_sum, o.lifter_ft_sum);
        f(lifter_contacts, o.lifter_contacts);
        for (auto [a, b] : {std::pair{&spectrum_ball_ball, &o.spectrum_ball_ball},
                            std::pair{&spectrum_ball_wall, &o.spectrum_ball_wall}}) {
            f(a->counts, b->counts);
            f(a->energy, b->energy);
            f(a->underflow, b->underflow);
            f(a->overflow, b->overflow);
        }
        f(events_ball_ball, o.events_ball_ball);
        f(events_ball_wall, o.events_ball_wall);
        f(ball_impact, o.ball_impact);
        f(ball_abrasion, o.ball_abrasion);
    }
    /// Add the rank-additive records of `o`; the identical ones are left as they are.
    void add_additive(const Ledger& o) {
        zip_additive(o, [](auto& a, const auto& b) {
            if constexpr (std::is_arithmetic_v<std::remove_reference_t<decltype(a)>>)
                a += b;
            else
                for (std::size_t k = 0; k < a.size(); ++k) a[k] += b[k];
        });
    }
    /// Zero the rank-additive records (in place, sizes kept); the identical ones are kept.
    void clear_additive() {
        zip_additive(*this, [](auto& a, const auto&) {
            if constexpr (std::is_arithmetic_v<std::remove_reference_t<decltype(a)>>)
                a = 0;
            else
                std::fill(a.begin(), a.end(), 0);
        });
    }

    void init(const Bookkeeping& b, int n_facets, int lifters) {
        if (b.facet_energies) {
            facet_impact.assign(static_cast<std::size_t>(n_facets), 0.0);
            facet_abrasion.assign(static_cast<std::size_t>(n_facets), 0.0);
        }
        n_lifters = b.lifter_forces ? lifters : 0;
        const auto nb = static_cast<std::size_t>(n_lifters) * 360;
        lifter_fn_sum.assign(nb, 0.0);
        lifter_ft_sum.assign(nb, 0.0);
        lifter_samples.assign(nb, 0);
        lifter_contacts.assign(nb, 0);
        lifter_contacts_now.assign(static_cast<std::size_t>(n_lifters), 0);
        lifter_fn_now.assign(static_cast<std::size_t>(n_lifters), 0.0);
        lifter_ft_now.assign(static_cast<std::size_t>(n_lifters), 0.0);
        if (b.spectra) {
            spectrum_ball_ball.init(b.spectra_bins, b.spectra_e_min, b.spectra_e_max);
            spectrum_ball_wall.init(b.spectra_bins, b.spectra_e_min, b.spectra_e_max);
        }
        ball_impact.assign(b.ball_classes.size(), 0.0);
        ball_abrasion.assign(b.ball_classes.size(), 0.0);
    }
};

} // namespace mw::sim
