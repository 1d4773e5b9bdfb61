#pragma once
/// \file
/// What a run books while it steps, as a RunTally: built at set-up from what the case asks for
/// (Bookkeeping) and composed of small records, each switchable on its own: the energy totals
/// and the drive torque (always: the energy balance and power need them), and in the recording
/// window the energies per facet, per ball and per ball size class, the lifter forces by angle
/// and the collision-event spectra. Each record has hooks for the lanes of a contact batch
/// (pair and wall; the books call the records of one batch in one pass over its lanes), for a
/// collision event that ends (the spectra) and for the end of a loop, and the tally one at the
/// end of a step. The
/// values live in the run's Ledger (its layout is the checkpoints').
///
/// Per step the engine asks the tally for a pair book (a contact::PairTally) and a wall book (a
/// contact::WallTally): each decides once, when it is made, which records book this step.
#include "millwear/contact/coef_table.hpp"
#include "millwear/contact/pair_driver.hpp"
#include "millwear/contact/wall_driver.hpp"
#include "millwear/sim/ledger.hpp"
#include "millwear/sim/walls.hpp"

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <vector>

namespace mw::sim {

/// The records of a run.
namespace record {

/// Impact, abrasion and quadrature energy by contact kind, whole run (always) and recording
/// window; the drive work and the window's clock at the end of the step.
struct EnergyTotals {
    Ledger& L;
    bool rec;
    Real imp = 0, abr = 0, quad = 0; ///< this step's ball-ball sums

    void pair_lane(const contact::PairBatch& bt, int i) {
        imp += bt.d_impact[i];
        abr += bt.d_abrasion[i];
        quad += bt.d_quadrature[i];
    }
    void pair_done() {
        L.impact[kind_ball_ball] += imp;
        L.abrasion[kind_ball_ball] += abr;
        L.quadrature[kind_ball_ball] += quad;
        if (rec) {
            L.rec_impact[kind_ball_ball] += imp;
            L.rec_abrasion[kind_ball_ball] += abr;
        }
    }
    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        const auto kind = static_cast<std::size_t>(kind_index(ln.kind));
        L.impact[kind] += wb.d_impact[q];
        L.abrasion[kind] += wb.d_abrasion[q];
        L.quadrature[kind] += wb.d_quadrature[q];
        if (rec) {
            L.rec_impact[kind] += wb.d_impact[q];
            L.rec_abrasion[kind] += wb.d_abrasion[q];
        }
    }
};

/// The drive torque of a mill's walls on the balls this step, about the axis (the shell, end
/// walls and lifters turn; static meshes do not).
struct DriveTorque {
    Ledger& L;
    Real torque = 0;

    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        // T = -sum (x_c x F_ball->wall) . z = sum (x_c x F_on_ball) . z
        if (ln.kind != geometry::WallKind::static_mesh)
            torque += ln.point.x() * wb.f[1][q] - ln.point.y() * wb.f[0][q];
    }
    void wall_done() { L.torque_now += torque; }
};

/// Impact and abrasion energy per ball (fields of the store), half of a pair's on each ball.
struct BallEnergies {
    ParticleStore& p;

    void pair_lane(const contact::PairBatch& bt, LocalIndex la, LocalIndex lb, int i) {
        const auto a = static_cast<std::size_t>(la);
        const auto b = static_cast<std::size_t>(lb);
        p.e_impact[a] += 0.5 * bt.d_impact[i];
        p.e_impact[b] += 0.5 * bt.d_impact[i];
        p.e_abrasion[a] += 0.5 * bt.d_abrasion[i];
        p.e_abrasion[b] += 0.5 * bt.d_abrasion[i];
    }
    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        p.e_impact[ln.ball] += wb.d_impact[q];
        p.e_abrasion[ln.ball] += wb.d_abrasion[q];
    }
};

/// Impact and abrasion energy per ball size class (ball wear, App. L), half of a pair's on
/// each ball's class. With one class the step's totals (no work per contact); with several,
/// the ball-ball contacts per contact into two sets of sums by the lane's parity (one set made
/// each add wait for the one before it on the same sum). `sums`: the caller's scratch.
struct SizeClasses {
    Ledger& L;
    const contact::CoefTable& coefs;
    const ParticleStore& p;
    std::vector<Real>& sums;
    std::size_t n;
    Real imp = 0, abr = 0; ///< one class: this loop's totals

    void begin() {
        if (n > 1) sums.assign(4 * n, 0.0);
    }
    /// One class: a lane into the totals.
    void pair_lane(const contact::PairBatch& bt, int i) {
        imp += bt.d_impact[i];
        abr += bt.d_abrasion[i];
    }
    /// Out of line: the common case books one size class from the totals.
    [[gnu::noinline]] void pair_batch_classes(const contact::PairBatch& bt,
                                              const LocalIndex* lane_a, const LocalIndex* lane_b,
                                              int m) {
        for (int i = 0; i < m; ++i) {
            const std::size_t sa = coefs.size_class(p, static_cast<std::size_t>(lane_a[i]));
            const std::size_t sb = coefs.size_class(p, static_cast<std::size_t>(lane_b[i]));
            Real* im = sums.data() + static_cast<std::size_t>(i & 1) * 2 * n;
            Real* ab = im + n;
            im[sa] += 0.5 * bt.d_impact[i];
            im[sb] += 0.5 * bt.d_impact[i];
            ab[sa] += 0.5 * bt.d_abrasion[i];
            ab[sb] += 0.5 * bt.d_abrasion[i];
        }
    }
    void pair_done() {
        if (n == 1) {
            L.ball_impact[0] += imp;
            L.ball_abrasion[0] += abr;
            return;
        }
        for (std::size_t k = 0; k < n; ++k) {
            L.ball_impact[k] += sums[k] + sums[2 * n + k];
            L.ball_abrasion[k] += sums[n + k] + sums[3 * n + k];
        }
    }
    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        if (n == 1) {
            imp += wb.d_impact[q];
            abr += wb.d_abrasion[q];
        } else {
            const std::size_t sz = coefs.size_class(p, ln.ball);
            L.ball_impact[sz] += wb.d_impact[q];
            L.ball_abrasion[sz] += wb.d_abrasion[q];
        }
    }
    void wall_done() {
        if (n != 1) return;
        L.ball_impact[0] += imp;
        L.ball_abrasion[0] += abr;
    }
};

/// Impact and abrasion energy per wall facet (and so per wear cell).
struct FacetEnergies {
    Ledger& L;

    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        if (ln.facet < 0) return;
        L.facet_impact[static_cast<std::size_t>(ln.facet)] += wb.d_impact[q];
        L.facet_abrasion[static_cast<std::size_t>(ln.facet)] += wb.d_abrasion[q];
    }
};

/// The force of the balls on each lifter, in the lifter's frame (normal radially outward,
/// tangential against the motion), per 1 degree of its centre angle at the mill rotation
/// `rotation` [rad]: summed in the lab frame over the step's contacts, projected at its end.
struct LifterForces {
    Ledger& L;
    const liner::MillLiner* liner; ///< null: no mill (then never on)
    Real rotation;

    void begin() {
        std::fill(L.lifter_fn_now.begin(), L.lifter_fn_now.end(), 0.0);
        std::fill(L.lifter_ft_now.begin(), L.lifter_ft_now.end(), 0.0);
        std::fill(L.lifter_contacts_now.begin(), L.lifter_contacts_now.end(), 0);
    }
    void wall_lane(const contact::WallBatch& wb, const contact::WallLane& ln, int q) {
        if (ln.kind != geometry::WallKind::lifter) return;
        const auto k = static_cast<std::size_t>(liner->lifter_of(ln.facet));
        L.lifter_fn_now[k] -= wb.f[0][q];
        L.lifter_ft_now[k] -= wb.f[1][q];
        ++L.lifter_contacts_now[k];
    }
    void wall_done() {
        for (int k = 0; k < L.n_lifters; ++k) {
            const auto uk = static_cast<std::size_t>(k);
            const Real th = lifter_centre_angle(*liner, k, rotation);
            const Real fx = L.lifter_fn_now[uk], fy = L.lifter_ft_now[uk];
            L.lifter_fn_now[uk] = -fx * std::sin(th) + fy * std::cos(th);
            L.lifter_ft_now[uk] = fx * std::cos(th) + fy * std::sin(th);
            Real deg = std::fmod(th * 180.0 / pi, 360.0);
            if (deg < 0) deg += 360.0;
            const auto bin = std::min<std::size_t>(static_cast<std::size_t>(deg), 359);
            const std::size_t at = uk * 360 + bin;
            L.lifter_fn_sum[at] += L.lifter_fn_now[uk];
            L.lifter_ft_sum[at] += L.lifter_ft_now[uk];
            ++L.lifter_samples[at];
            L.lifter_contacts[at] += L.lifter_contacts_now[uk];
        }
    }
};

/// The impact energy of each collision event that ends, log-binned, ball-ball and ball-wall.
struct Spectra {
    Ledger& L;

    void pair_ended(const ContactState& st) {
        L.spectrum_ball_ball.add(st.impact);
        ++L.events_ball_ball;
    }
    void wall_ended(const ContactState& st) {
        L.spectrum_ball_wall.add(st.impact);
        ++L.events_ball_wall;
    }
};

} // namespace record

/// Which records a run keeps (RunTally::records()).
struct TallyRecords {
    bool facets = false;        ///< energies per facet
    bool balls = false;         ///< energies per ball
    bool size_classes = false;  ///< energies per ball size class
    bool lifter_forces = false; ///< lifter forces by angle (a mill with lifters)
    bool spectra = false;       ///< collision-event spectra
};

/// The tally of one step's ball-ball contacts (a contact::PairTally).
class PairBook {
public:
    PairBook(Ledger& L, const TallyRecords& on, bool recording, const contact::CoefTable& coefs,
             ParticleStore& p, std::vector<Real>& size_sums)
        : totals_{L, recording}
        , balls_{p}
        , sizes_{L, coefs, p, size_sums, L.ball_impact.size()}
        , spectra_{L}
        , balls_on_(recording && on.balls)
        , sizes_on_(recording && on.size_classes)
        , spectra_on_(recording && on.spectra) {
        if (sizes_on_) sizes_.begin();
    }
    void batch(const contact::PairBatch& bt, const LocalIndex* lane_a, const LocalIndex* lane_b,
               int m) {
        // one pass over the lanes for the records booked per lane; several size classes per
        // batch, out of line
        const bool one_size = sizes_on_ && sizes_.n == 1;
        for (int i = 0; i < m; ++i) {
            totals_.pair_lane(bt, i);
            if (balls_on_) balls_.pair_lane(bt, lane_a[i], lane_b[i], i);
            if (one_size) sizes_.pair_lane(bt, i);
        }
        if (sizes_on_ && !one_size) [[unlikely]]
            sizes_.pair_batch_classes(bt, lane_a, lane_b, m);
    }
    void ended(const ContactState& st) {
        if (spectra_on_) spectra_.pair_ended(st);
    }
    void done() {
        if (sizes_on_) sizes_.pair_done();
        totals_.pair_done();
    }

private:
    record::EnergyTotals totals_;
    record::BallEnergies balls_;
    record::SizeClasses sizes_;
    record::Spectra spectra_;
    bool balls_on_, sizes_on_, spectra_on_;
};
static_assert(contact::PairTally<PairBook>);

/// The tally of one step's ball-wall contacts (a contact::WallTally); `WallSet` MillWalls adds
/// the drive torque and the lifter forces at the mill rotation `rotation` [rad].
template <class WallSet> class WallBook {
    static constexpr bool is_mill = std::is_same_v<WallSet, MillWalls>;

public:
    WallBook(Ledger& L, const TallyRecords& on, bool recording, const contact::CoefTable& coefs,
             ParticleStore& p, std::vector<Real>& size_sums, const WallSet& walls, Real rotation)
        : totals_{L, recording}
        , torque_{L}
        , balls_{p}
        , sizes_{L, coefs, p, size_sums, L.ball_impact.size()}
        , facets_{L}
        , lifters_{L, lifter_liner(walls), rotation}
        , spectra_{L}
        , balls_on_(recording && on.balls)
        , sizes_on_(recording && on.size_classes)
        , facets_on_(recording && on.facets)
        , lifters_on_(is_mill && recording && on.lifter_forces)
        , spectra_on_(recording && on.spectra) {
        if (lifters_on_) lifters_.begin();
    }
    bool events() const noexcept { return spectra_on_; }
    void batch(const contact::WallBatch& wb, const contact::WallLane* lanes, int m) {
        for (int q = 0; q < m; ++q) { // one pass over the lanes, every record per lane
            const contact::WallLane& ln = lanes[q];
            totals_.wall_lane(wb, ln, q);
            if (balls_on_) balls_.wall_lane(wb, ln, q);
            if (sizes_on_) sizes_.wall_lane(wb, ln, q);
            if (facets_on_) facets_.wall_lane(wb, ln, q);
            if constexpr (is_mill) {
                torque_.wall_lane(wb, ln, q);
                if (lifters_on_) lifters_.wall_lane(wb, ln, q);
            }
        }
    }
    void ended(const ContactState& st) { spectra_.wall_ended(st); }
    void done() {
        if (sizes_on_) sizes_.wall_done();
        torque_.wall_done();
        if (lifters_on_) lifters_.wall_done();
    }

private:
    static const liner::MillLiner* lifter_liner(const WallSet& w) noexcept {
        if constexpr (is_mill)
            return &w.liner;
        else
            return nullptr;
    }

    record::EnergyTotals totals_;
    record::DriveTorque torque_;
    record::BallEnergies balls_;
    record::SizeClasses sizes_;
    record::FacetEnergies facets_;
    record::LifterForces lifters_;
    record::Spectra spectra_;
    bool balls_on_, sizes_on_, facets_on_, lifters_on_, spectra_on_;
};

/// The records of a run and the Ledger they book into; built at set-up.
class RunTally {
public:
    RunTally() = default;
    /// The records `book` asks for, for walls of n_facets facets and n_lifters lifters (the
    /// Ledger sized for them).
    RunTally(const Bookkeeping& book, int n_facets, int n_lifters) {
        ledger_.init(book, n_facets, n_lifters);
        on_.facets = book.facet_energies && n_facets > 0;
        on_.balls = book.ball_energies;
        on_.size_classes = !book.ball_classes.empty();
        on_.lifter_forces = ledger_.n_lifters > 0;
        on_.spectra = book.spectra;
    }
    const TallyRecords& records() const noexcept { return on_; }
    Ledger& ledger() noexcept { return ledger_; }
    const Ledger& ledger() const noexcept { return ledger_; }

    /// The start of a step's forces: no drive torque yet.
    void begin_forces() noexcept { ledger_.torque_now = 0; }
    PairBook pairs(bool recording, const contact::CoefTable& coefs, ParticleStore& p) {
        return PairBook(ledger_, on_, recording, coefs, p, size_sums_);
    }
    template <class WallSet>
    WallBook<WallSet> walls(bool recording, const contact::CoefTable& coefs, ParticleStore& p,
                            const WallSet& w, Real rotation) {
        return WallBook<WallSet>(ledger_, on_, recording, coefs, p, size_sums_, w, rotation);
    }
    /// The drive work omega T dt of the forces just computed [J] (omega [rad/s], dt [s]).
    void book_drive_work(Real omega, Real dt, bool recording) noexcept {
        ledger_.drive_work += omega * ledger_.torque_now * dt;
        if (recording) {
            ledger_.rec_drive_work += omega * ledger_.torque_now * dt;
            ledger_.rec_torque_time += ledger_.torque_now * dt;
        }
    }
    /// The end of a step: its drive work and the recording window's clock.
    void end_of_step(Real omega, Real dt, bool recording) noexcept {
        book_drive_work(omega, dt, recording);
        if (recording) {
            ledger_.rec_time += dt;
            ++ledger_.rec_steps;
        }
    }

private:
    Ledger ledger_;
    TallyRecords on_;
    std::vector<Real> size_sums_; ///< the size classes' scratch sums (record::SizeClasses)
};

} // namespace mw::sim
