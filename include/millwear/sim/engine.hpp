#pragma once
/// \file
/// The DEM engine of one run: particles, contact laws, walls and the slab decomposition, and the
/// time step that ties them together (docs/architecture.md §3). The step reads top to bottom in
/// Engine::step(); physics formulas live in `contact`, `integrate` and `geometry`/`liner`, and
/// communication in `parallel` — this file only orders the stages and books the results.
#include "millwear/contact/coef_table.hpp"
#include "millwear/contact/contact_store.hpp"
#include "millwear/contact/table.hpp"
#include "millwear/core/pod_array.hpp"
#include "millwear/core/types.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/neighbor/pair_slots.hpp"
#include "millwear/neighbor/verlet_list.hpp"
#include "millwear/parallel/slab_decomposition.hpp"
#include "millwear/particles/store.hpp"
#include "millwear/sim/ledger.hpp"
#include "millwear/sim/mill_walls.hpp"
#include "millwear/sim/run_tally.hpp"
#include "millwear/sim/walls.hpp"

#include <mpi.h>

#include <array>
#include <cstdint>
#include <optional>
#include <variant>
#include <vector>

namespace mw::sim {

/// One particle to create (all ranks pass the same list; each keeps the ones in its slab).
struct ParticleInit {
    Vec3 position = Vec3::Zero();
    Vec3 velocity = Vec3::Zero();
    Vec3 omega = Vec3::Zero();
    Real radius = 0;
    TypeId material = 0;
};

struct EngineConfig {
    contact::LawConfig law;           ///< contact model and per-pair parameters
    Vec3 gravity = Vec3(0, -9.81, 0); ///< [m/s^2]
    Real dt = 0;                      ///< time step [s]
    Real skin = 0;                    ///< Verlet skin [m]; 0: 0.8 x the smallest radius
    Real z_min = 0, z_max = 0;        ///< axial extent of the slab decomposition [m]
    int rebalance_every = 20;         ///< rebuilds between slab rebalances (0 = never)
    /// Rebalance on each rank's measured compute time per owned ball instead of one per ball
    /// (scene.balance = "time"): slabs on slower cores get fewer balls. The bounds then depend
    /// on timings, so a rerun is not bitwise the same.
    bool balance_by_time = false;
    /// The clock of balance_by_time [s] (steady_clock when null; tests give a fake one).
    double (*work_clock)() = nullptr;
    int sort_every = 10;       ///< rebuilds between spatial sorts (0 = never)
    Real blowup_overlap = 0.5; ///< largest overlap / radius before a run is stopped
    Bookkeeping book;          ///< which optional records to keep
    /// Visit only the balls that can reach a wall before the next rebuild (Engine's wall
    /// candidates); false visits every ball (the same result, slower: for tests).
    bool wall_candidates = true;
};

/// Energy totals over all ranks (collective to compute) [J]: the terms of the energy balance
/// (docs/physics.md §4, docs/contact.md §7)
///   drive work = kinetic + potential + stored + impact + abrasion + quadrature,
/// each side counted from the start of the run; what the two sides differ by is the balance's
/// residual (energy_balance_residual(), energy_balance_error()).
struct EnergyState {
    Real kinetic = 0;   ///< translational + rotational
    Real potential = 0; ///< -m g . x
    /// elastic energy of the live contacts from their states: normal springs and tangential
    /// springs k_t |xi|^2 / 2 (ContactLaw::stored_energy)
    Real stored = 0;
    Real stored_tangential = 0; ///< the tangential springs' part of `stored`
    Real impact = 0;            ///< impact energy booked since the start
    Real abrasion = 0;          ///< abrasion energy booked since the start
    /// The contacts' quadrature remainder since the start (<= 0): what the quadrature gave their
    /// dissipation below 0, booked as neither impact nor abrasion (Ledger::quadrature)
    Real quadrature = 0;
    Real drive_work = 0; ///< work done by the moving walls on the balls since the start
    /// kinetic + potential + stored + impact + abrasion + quadrature - drive work: constant for an
    /// exact integrator
    Real total() const {
        return kinetic + potential + stored + impact + abrasion + quadrature - drive_work;
    }
};

class Engine {
public:
    /// The engine of `init`'s particles in `walls`. `cfg` and `init` hold validated values (a
    /// case's are checked by io::load_case and the scene builders, naming the case file and
    /// key): a dt <= 0, no particles, more than HistoryId's maximum, a radius <= 0 or a material
    /// index outside cfg.law are the caller's mistake and throw std::invalid_argument.
    Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, const std::vector<ParticleInit>& init)
        : Engine(comm, std::move(cfg), std::move(walls), init, nullptr, nullptr) {}
    /// The same, and frees `init` once its particles are in the store, before the first pair
    /// list is built (so that the run's peak memory is not that list plus the store).
    Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, std::vector<ParticleInit>&& init)
        : Engine(comm, std::move(cfg), std::move(walls), init, &init, nullptr) {}
    /// One rank's part of the particles (sim::build_scene with a sim::ScenePart): `init` holds
    /// the particles of this rank's first slab (equal slabs over [z_min, z_max],
    /// parallel::SlabDecomposition::equal_bounds) and `ids` their global ids, a particle's place
    /// in the whole list. The radii and the count are reduced over the ranks; any rank may hold
    /// none. Frees `init` and `ids` as the constructor above frees `init`. Collective.
    Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, std::vector<ParticleInit>&& init,
           PodArray<GlobalId>&& ids)
        : Engine(comm, std::move(cfg), std::move(walls), init, &init, &ids) {}

    /// One velocity-Verlet step of every stage (docs/architecture.md §3).
    void step();
    /// `n` steps.
    void run(std::int64_t n) {
        for (std::int64_t k = 0; k < n; ++k) step();
    }

    // ---- state ---------------------------------------------------------------------------
    const ParticleStore& particles() const noexcept { return store_; }
    ParticleStore& particles() noexcept { return store_; }
    Real time() const noexcept { return time_; }
    std::int64_t step_count() const noexcept { return step_; }
    Real dt() const noexcept { return cfg_.dt; }
    const EngineConfig& config() const noexcept { return cfg_; }
    const Walls& walls() const noexcept { return walls_; }
    /// The mill liner, to change its lifter heights between wear steps (nullptr: no mill).
    liner::MillLiner* mill_liner() noexcept {
        MillWalls* m = walls_.mill_mut();
        return m ? &m->liner : nullptr;
    }
    const parallel::SlabDecomposition& decomposition() const noexcept { return decomp_; }
    MPI_Comm comm() const noexcept { return comm_; }
    std::int64_t rebuilds() const noexcept { return rebuilds_; }
    std::size_t halo_bytes_per_step() const noexcept;
    std::size_t n_pairs() const noexcept { return pairs_.size(); }
    /// Interaction cutoff of the halo: 2 r_max + skin [m].
    Real cutoff() const noexcept { return cutoff_; }
    /// Heap bytes held by this rank's particle, list and contact arrays (capacities).
    std::size_t memory_bytes() const noexcept;
    /// The run's records (RunTally, built from EngineConfig::book) and their values.
    const RunTally& tally() const noexcept { return tally_; }
    Ledger& ledger() noexcept { return tally_.ledger(); }
    const Ledger& ledger() const noexcept { return tally_.ledger(); }

    /// Collective: global particle count.
    std::int64_t global_count() const;
    /// Collective: energies for the balance of docs/physics.md §4.
    EnergyState energy() const;
    /// Live contacts in rank-independent form (for checkpoints).
    std::vector<HistoryEntry> history() const;
    /// Calls `f(owner, partner, state)` for each entry of history(), in the same order, without
    /// a copy of the history (a checkpoint writes it column by column).
    template <class F> void for_each_history(F&& f) const {
        contacts_.for_each_history(pairs_, store_, f);
    }
    /// Positions of the owned particles at the last rebuild (interleaved, store order).
    const std::vector<Real>& rebuild_positions() const noexcept {
        return verlet_.reference_positions();
    }
    /// Replace all particles (with their forces) and contact history by a checkpoint's.
    /// Exact continuation (same rank count): `bounds` are the saved slab bounds, `owned` is in
    /// the saved store order and `rebuild_positions` are the saved positions of the last
    /// rebuild; the halo and lists are then rebuilt from those positions, which reproduces the
    /// lists of the interrupted run, and the current positions are put back. Without them
    /// (another rank count) the particles are redistributed and the lists built afresh.
    /// Pass `owned` and `history` with std::move where the caller no longer needs them (no copy of
    /// the largest arrays while the lists are rebuilt); `owned` may be particles() itself (a
    /// checkpoint read straight into the engine's arrays). `rebuild_positions` is swapped with the
    /// store's positions for the build (no copy): its content is unspecified afterwards.
    /// Collective.
    void restore(ParticleStore owned, HistoryList history, Real time, std::int64_t step,
                 std::int64_t rebuilds, const std::vector<Real>* bounds,
                 std::vector<Real>* rebuild_positions);

    /// A flag (set from a signal handler) that stops the run: step() folds it into the rebuild
    /// reduction at no extra cost, and interrupted() is then true on every rank.
    void set_interrupt_flag(const volatile int* flag) noexcept { interrupt_ = flag; }
    bool interrupted() const noexcept { return interrupted_; }

    /// Turn the recording window on or off (facet, cell, ball and lifter records).
    void set_recording(bool on) noexcept { recording_ = on; }
    bool recording() const noexcept { return recording_; }

private:
    Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, const std::vector<ParticleInit>& init,
           std::vector<ParticleInit>* consume, PodArray<GlobalId>* ids);

    // ---- the stages of a step, in order (step()) ---------------------------------------
    /// v(n+1/2), x(n+1), the half-skin test and the owned force and torque zeroed, in one pass;
    /// the clock advanced. Returns whether a ball moved more than half the skin.
    bool first_half_kick_and_drift();
    /// One reduction over the ranks: whether any rank must rebuild (and whether a stop signal
    /// arrived: interrupted()).
    bool rebuild_due(bool moved);
    /// Overlaps, NaN and escaped balls since the last check: RunFailure (collective).
    void check_health();
    /// The free heap given back (release_free_heap()): the last rebuild's temporaries are not
    /// resident beside the next one's peak.
    void trim_heap() const;
    /// History out, migrate, sort, halo, lists, classes, history in.
    void rebuild();
    /// Ghost positions and velocities from their owners.
    void forward_halo() { halo_->forward(store_); }
    /// Zeroes force and torque of the local particles [zero_from, size) (those below must be 0
    /// already: the first half-kick zeroes the owned ones as it reads them).
    void zero_forces(std::size_t zero_from);
    void pair_forces();
    void wall_forces();
    /// Ghost force, torque and ball energies summed back onto their owners.
    void reverse_halo() { halo_->reverse(store_); }
    /// v(n+1).
    void second_half_kick();
    /// The drive work of the step and the recording window's clock (RunTally::end_of_step).
    void end_of_step_records() { tally_.end_of_step(walls_.omega(), cfg_.dt, recording_); }

    /// How a rebuild runs.
    struct RebuildOptions {
        /// Rebalance and spatially sort when due (off when restoring a checkpoint).
        bool reorganise = true;
        /// The Verlet list copies its reference positions (false: restore() hands them over
        /// afterwards, and finds the wall candidates then).
        bool own_reference = true;
        /// The force and torque arrays hold nothing read before zero_forces() (a rebuild in a
        /// step; not a restore, whose forces are the checkpoint's): the rebuild's temporaries
        /// may live there (the rebuild arena, engine.cpp).
        bool forces_dead = false;
    };
    void rebuild_with(HistoryList hist, RebuildOptions opt);
    /// Classify the local particles (after a rebuild): the constants of new classes and their
    /// kicks' factors.
    void classify();
    void find_wall_candidates();

    MPI_Comm comm_;
    EngineConfig cfg_;
    /// The law, its per-material-pair parameters and the constants of the ball classes.
    contact::CoefTable coefs_;
    Walls walls_;
    parallel::SlabDecomposition decomp_;
    std::optional<parallel::HaloPlan> halo_;
    ParticleStore store_;
    neighbor::VerletList verlet_;
    neighbor::PairList pairs_;
    /// The live contacts (ball-ball by pair slot, ball-wall by ball and wall slot).
    contact::ContactStore contacts_;
    /// Per ball class: dt/2 / m and dt/2 I^-1, the kicks' factors (integrate::KickTable).
    std::vector<Real> kick_hm_, kick_hi_;
    integrate::KickTable kick_table() const noexcept {
        if (!coefs_.has_classes()) return {};
        return {coefs_.class_of(), kick_hm_.data(), kick_hi_.data()};
    }
    /// The balls of a mill that can reach a wall before the next rebuild.
    MillWallCandidates wall_cand_;

    /// balance_by_time: compute seconds of this rank since the last rebalance, counted between
    /// work_begin() and work_end() (the waits of the halo and the step's reduction are outside).
    double work_seconds_ = 0, work_from_ = 0;
    bool timed_ = false; ///< balance_by_time on more than one rank
    void work_begin() {
        if (timed_) work_from_ = work_now();
    }
    void work_end() {
        if (timed_) work_seconds_ += work_now() - work_from_;
    }
    double work_now() const;

    RunTally tally_; ///< the records the case asks for, in their Ledger
    Real time_ = 0;
    std::int64_t step_ = 0;
    std::int64_t rebuilds_ = 0;
    Real cutoff_ = 0;
    Real max_overlap_ratio_ = 0; ///< largest overlap / min radius since the last health check
    bool recording_ = false;
    std::int64_t escaped_ = 0;
    const volatile int* interrupt_ = nullptr;
    bool interrupted_ = false;
};

} // namespace mw::sim
