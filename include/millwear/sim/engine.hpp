#pragma once
/// \file
/// The DEM engine of one run: particles, contact laws, walls and the slab decomposition, and the
/// time step that ties them together (DESIGN.md §1). The step reads top to bottom in
/// Engine::step(); physics formulas live in `contact`, `integrate` and `geometry`/`liner`, and
/// communication in `parallel` — this file only orders the stages and books the results.
#include "millwear/contact/batch.hpp"
#include "millwear/contact/table.hpp"
#include "millwear/core/pod_array.hpp"
#include "millwear/core/types.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/neighbor/pair_slots.hpp"
#include "millwear/neighbor/verlet_list.hpp"
#include "millwear/parallel/slab_decomposition.hpp"
#include "millwear/particles/store.hpp"
#include "millwear/sim/ledger.hpp"
#include "millwear/sim/walls.hpp"

#include <mpi.h>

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

/// Energy totals over all ranks (collective to compute) [J].
struct EnergyState {
    Real kinetic = 0;   ///< translational + rotational
    Real potential = 0; ///< -m g . x
    Real stored = 0;    ///< elastic energy of the normal springs
    /// impact + abrasion since the start, plus the tangential work that went into tangential
    /// springs (Ledger::spring_work), so that the balance closes with `stored` normal-only
    Real dissipated = 0;
    Real drive_work = 0; ///< work done by the moving walls on the balls since the start
    /// mechanical + dissipated - drive work: constant for an exact integrator
    Real total() const { return kinetic + potential + stored + dissipated - drive_work; }
};

/// How the engine's pair loop finds a pair's constants: one ball class (one set for every pair),
/// a table per pair of classes, or computed per contact (more than Engine::max_classes classes).
enum class PairConstants { one_class, class_table, per_contact };

class Engine {
public:
    Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, const std::vector<ParticleInit>& init)
        : Engine(comm, std::move(cfg), std::move(walls), init, nullptr, nullptr) {}
    /// The same, and frees `init` once its particles are in the store, before the first pair
    /// list is built (the peak memory of a run is then no longer that list plus the store).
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

    /// One velocity-Verlet step of every stage (DESIGN.md §1).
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
    Ledger& ledger() noexcept { return ledger_; }
    const Ledger& ledger() const noexcept { return ledger_; }

    /// Collective: global particle count.
    std::int64_t global_count() const;
    /// Collective: energies for the balance of PHYSICS.md §4.
    EnergyState energy() const;
    /// Live contacts in rank-independent form (for checkpoints).
    std::vector<HistoryEntry> history() const;
    /// Calls `f(owner, partner, state)` for each entry of history(), in the same order, without
    /// a copy of the history (a checkpoint writes it column by column).
    template <class F> void for_each_history(F&& f) const {
        // the ball-ball contacts in pair order: (owner, partner) = the pair's ids (the smaller
        // id first, as the pair list orders them)
        pair_slots_.for_each_live([&](std::size_t k, std::int32_t s) {
            f(store_.id[static_cast<std::size_t>(pairs_.a[k])],
              store_.id[static_cast<std::size_t>(pairs_.b[k])],
              contacts_[static_cast<std::size_t>(s)]);
        });
        for (const auto& w : wall_prev_) {
            const HistoryEntry h = wall_entry(w);
            f(h.owner, h.partner, h.state);
        }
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
    void rebuild();
    /// `reorganise`: rebalance and spatially sort when due (off when restoring a checkpoint).
    /// `own_reference`: the Verlet list copies its reference positions (false: restore() hands
    /// them over afterwards, and finds the wall candidates then). `forces_dead`: the force and
    /// torque arrays hold nothing the caller reads before compute_forces() zeroes them (a
    /// rebuild in a step: not a restore, whose forces are the checkpoint's), so the lookup's
    /// temporaries are placed in them (Scratch) instead of the heap.
    void rebuild_with(HistoryList hist, bool reorganise = true, bool own_reference = true,
                      bool forces_dead = false);
    /// Zeroes force and torque of the local particles [zero_from, size) (those below must be 0
    /// already: step() zeroes the owned ones as it reads them), then computes them.
    void compute_forces(std::size_t zero_from = 0);
    template <class Law, class Table> void pair_forces(const Law& law, const Table& table);
    template <PairConstants Mode, class Law, class Table>
    void pair_loop(const Law& law, const Table& table);
    /// The ball wear of a flushed batch of m lanes per size class, into size_sums_ (several
    /// size classes; `by_class`: the balls' classes hold their size class). Out of the pair
    /// loop, which books one size class from its totals.
    [[gnu::noinline]] void book_size_classes(const contact::PairBatch& bt, const LocalIndex* lane_a,
                                             const LocalIndex* lane_b, int m, bool by_class);
    template <class Law, class Table, class WallSet>
    void wall_forces(const Law& law, const Table& table, const WallSet& walls);
    void check_health();

    MPI_Comm comm_;
    EngineConfig cfg_;
    contact::AnyLaw law_;
    Walls walls_;
    parallel::SlabDecomposition decomp_;
    std::optional<parallel::HaloPlan> halo_;
    ParticleStore store_;
    neighbor::VerletList verlet_;
    neighbor::PairList pairs_;
    /// Aligned with pairs_: whether the pair touches, and the index in contacts_ of its live
    /// contact (neighbor::PairSlots: about 0.3 B a pair, was a 4-byte index a pair). The pairs
    /// that do not touch (three quarters of the listed ones) cost no state at all.
    neighbor::PairSlots pair_slots_;
    /// The state of the live ball-ball contacts, in no particular order: pair_slots_ holds each
    /// pair's entry, and the pair's ids are the contact's (so the entries carry none: 36 B, not
    /// the 44 B of a HistoryEntry). A rebuild numbers the live contacts in pair order, and each
    /// keeps its entry until the next rebuild; a contact that begins at another pair takes an
    /// entry from free_slots_ (or a new one) and leaves it there when it ends. A rebuild widens
    /// the array in place into the history that migrate() moves (rebuild()) and narrows it back
    /// in pair order (rebuild_with()): no second copy.
    PodArray<ContactState> contacts_;
    std::vector<std::int32_t> free_slots_;

    /// Ball classes: distinct (radius, mass, material); a charge has a few (its size classes),
    /// so the constants of every pair of classes are precomputed once (pair_coef_) instead of
    /// per contact and step. Above max_classes the pair loop computes them per contact.
    struct BallClass {
        Real radius, mass;
        TypeId material;
    };
    static constexpr std::size_t max_classes = 64;
    std::vector<BallClass> classes_;
    std::vector<std::uint8_t> class_of_; ///< per local particle (owned and ghosts), at rebuild
    bool class_table_ = false;           ///< every local particle has a class
    /// Per class: dt/2 / m and dt/2 I^-1, the kicks' factors (integrate::KickTable).
    std::vector<Real> kick_hm_, kick_hi_;
    /// Per class: its ball size class (nearest_ball_class() of Bookkeeping::ball_classes).
    std::vector<std::int32_t> size_class_of_;
    std::vector<Real> size_sums_; ///< the pair loop's sums per size class (pair_loop())
    integrate::KickTable kick_table() const noexcept {
        if (!class_table_) return {};
        return {class_of_.data(), kick_hm_.data(), kick_hi_.data()};
    }
    /// Per pair of classes (row-major): the law's Coef and the pair geometry.
    template <class Law> using PairCoef = contact::BallPairCoef<Law>;
    std::variant<std::vector<PairCoef<contact::LinearLaw>>,
                 std::vector<PairCoef<contact::HertzMindlinLaw>>>
        pair_coef_;
    /// Per (ball class, wall material) (row-major): the law's Coef of a ball against a wall
    /// (R* = r, m* = m), for the wall contacts.
    std::variant<std::vector<typename contact::LinearLaw::Coef>,
                 std::vector<typename contact::HertzMindlinLaw::Coef>>
        wall_coef_;
    /// Classify the local particles (after a rebuild) and refresh pair_coef_ and wall_coef_ for
    /// new classes.
    void classify();

    struct WallRecord {
        LocalIndex ball;
        int slot;
        ContactState state;
    };
    std::vector<WallRecord> wall_prev_, wall_next_; ///< sorted by ball
    /// A wall record in rank-independent form (the ball's id, the wall's partner code).
    HistoryEntry wall_entry(const WallRecord& w) const {
        return {static_cast<HistoryId>(store_.id[static_cast<std::size_t>(w.ball)]),
                static_cast<HistoryId>(wall_partner(w.slot)), w.state};
    }
    /// The owned balls that can touch a wall before the next rebuild (ascending), in a mill
    /// without static meshes: those whose position at the last rebuild is within half a skin
    /// of an end wall, of the shell, or of the lifter zone (rho >= wall_free_radius - r) where a
    /// lifter can be in reach, plus those with a wall record. A ball moves less than half a skin
    /// between rebuilds, so the others touch nothing and the wall loop skips them (the same
    /// contacts, in the same order). `lifter`: whether it can reach a lifter
    /// (MillLiner::lifter_reachable within half a skin and wall_cand_window_ of the rotation
    /// wall_cand_rotation_). The candidates are found again when the rotation leaves that window or
    /// the liner's revision changes.
    struct WallCandidate {
        LocalIndex ball;
        std::uint32_t run_begin, run_end; ///< its lifter triangles: wall_runs_[begin, end)
    };
    std::vector<WallCandidate> wall_cand_;
    std::vector<int> wall_runs_; ///< MillLiner::lifter_candidates' runs of all candidates
    bool wall_cand_all_ = true;  ///< every owned ball is a candidate (and may reach a lifter)
    std::uint64_t wall_cand_revision_ = 0;               ///< the liner's, when wall_cand_ was made
    Real wall_cand_rotation_ = 0, wall_cand_window_ = 0; ///< [rad]
    void find_wall_candidates();
    /// release_free_heap() at a rebuild (the free heap under its peak; see engine.cpp).
    void release_rebuild_temporaries() const;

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

    Ledger ledger_;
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
