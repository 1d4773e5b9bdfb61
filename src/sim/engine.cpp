#include "millwear/sim/engine.hpp"

#include "millwear/core/error.hpp"
#include "millwear/core/free_heap.hpp"
#include "millwear/core/scratch.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/neighbor/spatial_sort.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace mw::sim {
namespace {

Real min_radius(const std::vector<ParticleInit>& init) {
    Real r = std::numeric_limits<Real>::infinity();
    for (const auto& p : init) r = std::min(r, p.radius);
    return r;
}
Real max_radius(const std::vector<ParticleInit>& init) {
    Real r = 0;
    for (const auto& p : init) r = std::max(r, p.radius);
    return r;
}

} // namespace

Engine::Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, const std::vector<ParticleInit>& init,
               std::vector<ParticleInit>* consume, PodArray<GlobalId>* ids)
    : comm_(comm)
    , cfg_(std::move(cfg))
    , coefs_(contact::make_law(cfg_.law), cfg_.law.materials.size(), cfg_.dt,
             cfg_.book.ball_classes)
    , walls_(std::move(walls))
    , decomp_(comm, cfg_.z_min, cfg_.z_max) {
    // The engine's inputs are validated values (a case's by io::load_case and the scene
    // builders, naming the case file and key): what is out of range here is the caller's mistake.
    if (!(cfg_.dt > 0))
        throw std::invalid_argument(
            fmt::format("Engine: EngineConfig::dt must be > 0, got {}", cfg_.dt));
    // a part (ids given): this rank's particles of a list that the ranks hold between them
    if (ids != nullptr && ids->size() != init.size())
        throw std::invalid_argument("Engine: one id per particle of the part");
    const parallel::Comm& cm = decomp_.comm();
    const auto n_init = static_cast<std::int64_t>(init.size());
    const std::int64_t n_total = ids != nullptr ? cm.sum(n_init) : n_init;
    if (n_total == 0) throw std::invalid_argument("Engine: no particles given");
    // ids are the particles' places in the list, and history entries hold them in 32 bits
    if (n_total > std::int64_t{std::numeric_limits<HistoryId>::max()})
        throw std::invalid_argument(
            fmt::format("Engine: {} particles given; at most {} (HistoryId)", n_total,
                        std::numeric_limits<HistoryId>::max()));
    // Every rank reduces the same list (r_min/r_max global without communication), or a part
    // of it (reduced over the ranks).
    Real r_min = min_radius(init), r_max = max_radius(init);
    if (ids != nullptr) {
        r_min = cm.min(r_min);
        r_max = cm.max(r_max);
    }
    if (!(r_min > 0))
        throw std::invalid_argument(
            fmt::format("Engine: a particle radius must be > 0, got {}", r_min));
    if (cfg_.skin <= 0) cfg_.skin = 0.8 * r_min; // the case default (scene.skin)
    cutoff_ = 2 * r_max + cfg_.skin;
    timed_ = cfg_.balance_by_time && decomp_.size() > 1 && cfg_.rebalance_every > 0;

    const std::size_t n_mat = cfg_.law.materials.size();
    const auto id_of = [&](std::size_t k) {
        return ids != nullptr ? (*ids)[k] : static_cast<GlobalId>(k);
    };
    // the first particle of an unknown material, on every rank (a part's may be on one only)
    GlobalId bad = std::numeric_limits<GlobalId>::max();
    for (std::size_t k = 0; k < init.size() && bad == std::numeric_limits<GlobalId>::max(); ++k)
        if (init[k].material >= n_mat) bad = id_of(k);
    if (ids != nullptr) bad = cm.min(bad);
    if (bad != std::numeric_limits<GlobalId>::max())
        throw std::invalid_argument(fmt::format("Engine: particle {}'s material index is not "
                                                "one of the {} of EngineConfig::law",
                                                bad, n_mat));
    // a part is this rank's already (the same slabs; a particle in another rank's slab would
    // move there at the first rebuild's migration)
    const auto mine_here = [&](const ParticleInit& p) {
        return ids != nullptr || decomp_.owner_of(p.position.z()) == decomp_.rank();
    };
    std::size_t mine = 0;
    for (const auto& p : init) mine += mine_here(p) ? 1 : 0;
    store_.ball_energies = cfg_.book.ball_energies; // fields of the store only when asked for
    reserve(store_, mine);
    store_.mass_per_r3.clear();
    for (const auto& m : cfg_.law.materials)
        store_.mass_per_r3.push_back(mass_per_r3_of(m.density));
    for (std::size_t k = 0; k < init.size(); ++k) {
        const auto& p = init[k];
        if (!mine_here(p)) continue;
        push_particle(store_, id_of(k), p.material, p.radius, p.position, p.velocity, p.omega);
    }
    store_.n_owned = store_.size();
    if (consume != nullptr) std::vector<ParticleInit>().swap(*consume); // frees `init`
    if (ids != nullptr) *ids = PodArray<GlobalId>();                    // freed, as `init`
    tally_ = RunTally(cfg_.book, walls_.n_facets(), walls_.n_lifters());
    // the first lists, and the forces at t = 0 for the first half-kick
    check_health();
    trim_heap();
    rebuild();
    zero_forces(0);
    pair_forces();
    wall_forces();
    reverse_halo();
    tally_.book_drive_work(walls_.omega(), cfg_.dt, recording_);
}

double Engine::work_now() const {
    if (cfg_.work_clock != nullptr) return cfg_.work_clock();
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
}

std::int64_t Engine::global_count() const {
    return decomp_.comm().sum(static_cast<std::int64_t>(store_.n_owned));
}

std::size_t Engine::halo_bytes_per_step() const noexcept {
    return halo_ ? halo_->bytes_per_forward() : 0;
}

std::size_t Engine::memory_bytes() const noexcept {
    std::size_t b = 0;
    for_each_field(const_cast<ParticleStore&>(store_), [&](auto, auto& v, Sync) {
        using V = std::decay_t<decltype(v)>;
        if constexpr (std::is_same_v<V, Field3>)
            b += v.storage().capacity() * sizeof(Real);
        else
            b += v.capacity() * sizeof(typename V::value_type);
    });
    b += pairs_.a.bytes() + pairs_.b.bytes() + contacts_.memory_bytes();
    b += coefs_.memory_bytes();
    b += verlet_.memory_bytes();
    return b;
}

// ---------------------------------------------------------------------------------------------
// The time step (docs/architecture.md §3): its stages, in order.
// ---------------------------------------------------------------------------------------------
void Engine::step() {
    const bool moved = first_half_kick_and_drift();
    if (rebuild_due(moved)) {
        check_health();
        trim_heap(); // the last rebuild's temporaries: not resident beside this one's peak
        rebuild();   // migrate, re-sort, new halo and lists; carries the contact history
        zero_forces(0);
    } else {
        forward_halo();
        zero_forces(store_.n_owned); // the owned force and torque are 0 already
    }
    pair_forces();
    wall_forces();
    reverse_halo();
    second_half_kick();
    end_of_step_records();
}

bool Engine::first_half_kick_and_drift() {
    work_begin();
    const bool moved =
        integrate::first_half_step(store_, cfg_.dt, cfg_.gravity, verlet_.reference_positions(),
                                   verlet_.half_skin_limit2(), kick_table());
    work_end();
    time_ += cfg_.dt;
    ++step_;
    return moved;
}

bool Engine::rebuild_due(bool moved) {
    const int stop = (interrupt_ != nullptr && *interrupt_ != 0) ? 2 : 0;
    const int flags = decomp_.comm().max((moved ? 1 : 0) | stop);
    if (flags & 2) interrupted_ = true;
    return (flags & 1) != 0;
}

void Engine::zero_forces(std::size_t zero_from) {
    const std::size_t n = store_.size();
    std::fill(store_.force.raw().data() + 3 * zero_from, store_.force.raw().data() + 3 * n, 0.0);
    std::fill(store_.torque.raw().data() + 3 * zero_from, store_.torque.raw().data() + 3 * n, 0.0);
    tally_.begin_forces();
}

void Engine::pair_forces() {
    work_begin();
    coefs_.visit([&](const auto& law, const auto&) {
        PairBook book = tally_.pairs(recording_, coefs_, store_);
        const Real r =
            contact::compute_pair_forces(law, coefs_, store_, pairs_, contacts_, cfg_.dt, book);
        max_overlap_ratio_ = std::max(max_overlap_ratio_, r);
    });
    work_end();
}

void Engine::wall_forces() {
    work_begin();
    coefs_.visit([&](const auto& law, const auto&) {
        walls_.visit([&](const auto& ws) {
            using WallSet = std::decay_t<decltype(ws)>;
            Real r = 0;
            if constexpr (std::is_same_v<WallSet, MillWalls>) {
                const Real rotation = ws.rotation0 + ws.omega * time_;
                // the liner changed (a wear step) or turned out of the window: the candidates
                if (wall_cand_.stale(ws, rotation)) find_wall_candidates();
                const MillWallSource src(ws, wall_cand_, rotation, store_.n_owned);
                WallBook<MillWalls> book = tally_.walls(recording_, coefs_, store_, ws, rotation);
                r = contact::compute_wall_forces(law, coefs_, store_, src, contacts_, cfg_.dt,
                                                 book);
            } else {
                const StaticWallSource src(ws, store_.n_owned);
                WallBook<WallSet> book = tally_.walls(recording_, coefs_, store_, ws, 0.0);
                r = contact::compute_wall_forces(law, coefs_, store_, src, contacts_, cfg_.dt,
                                                 book);
            }
            max_overlap_ratio_ = std::max(max_overlap_ratio_, r);
        });
    });
    work_end();
}

void Engine::second_half_kick() {
    work_begin();
    integrate::second_half(store_, cfg_.dt, cfg_.gravity, kick_table()); // v(n+1)
    work_end();
}

void Engine::classify() {
    if (!coefs_.classify(store_)) return;
    // the kicks' factors per class, with the integrator's operations (h = dt / 2)
    const std::vector<contact::BallClass>& classes = coefs_.classes();
    kick_hm_.resize(classes.size());
    kick_hi_.resize(classes.size());
    for (std::size_t c = 0; c < classes.size(); ++c) {
        const integrate::KickFactors k =
            integrate::kick_factors(cfg_.dt / 2, classes[c].mass, classes[c].radius);
        kick_hm_[c] = k.hm;
        kick_hi_[c] = k.hi;
    }
}

// ---------------------------------------------------------------------------------------------
// Rebuild: history out, migrate, sort, halo, lists, history in.
// ---------------------------------------------------------------------------------------------
std::vector<HistoryEntry> Engine::history() const {
    std::vector<HistoryEntry> h;
    h.reserve(contacts_.n_live());
    for_each_history([&](GlobalId owner, GlobalId partner, const ContactState& st) {
        h.push_back({static_cast<HistoryId>(owner), static_cast<HistoryId>(partner), st});
    });
    return h;
}

void Engine::check_health() {
    // Instability (overlaps beyond the set fraction of a radius, NaN) and escaped balls stop the
    // run with a clear message; the driver catches RunFailure, checkpoints and exits 1.
    Real local_bad = 0;
    std::int64_t local_escaped = 0;
    const MillWalls* mw = walls_.mill();
    const bool mill = mw != nullptr;
    const Real r_limit = mill ? mw->liner.radius() : 0.0;
    for (std::size_t i = 0; i < store_.n_owned; ++i) {
        const Vec3 x = store_.position[i];
        if (!std::isfinite(x.x()) || !std::isfinite(x.y()) || !std::isfinite(x.z()) ||
            !std::isfinite(store_.velocity[i].squaredNorm()))
            local_bad = std::numeric_limits<Real>::infinity();
        if (mill) {
            const Real rad = store_.radius[i];
            const Real lim = r_limit + rad;
            // hypot only near the limit: well inside it, x^2 + y^2 (a few ulps off) decides alike
            const bool inside = x.x() * x.x() + x.y() * x.y() < lim * lim * (1 - 1e-9) ||
                                !(std::hypot(x.x(), x.y()) > lim);
            if (!inside || x.z() < cfg_.z_min - rad || x.z() > cfg_.z_max + rad) ++local_escaped;
        }
    }
    const Real ratio = decomp_.comm().max(std::max(max_overlap_ratio_, local_bad));
    if (!(ratio <= cfg_.blowup_overlap))
        throw RunFailure(fmt::format(
            "unstable at step {} (t = {:.6g} s): largest overlap {:.3g} of a radius (limit {}); "
            "reduce scene.dt or scene.dt_fraction (dt = {:.4g} s)",
            step_, time_, ratio, cfg_.blowup_overlap, cfg_.dt));
    max_overlap_ratio_ = 0;
    escaped_ = decomp_.comm().sum(local_escaped);
    if (escaped_ > 0)
        throw RunFailure(fmt::format("{} ball(s) left the mill at step {} (t = {:.6g} s): check "
                                     "the liner geometry for gaps and the time step",
                                     escaped_, step_, time_));
}

namespace {
/// Where a rebuild's temporaries live: the store's force and torque arrays while their values
/// are dead (RebuildOptions::forces_dead; zero_forces() follows the rebuild), memory that is
/// resident already, so that no free block of the heap stays behind under the next rebuild's
/// peak; else storage of their own. Each area is lent to one Scratch at a time.
class RebuildArena {
public:
    RebuildArena(ParticleStore& p, bool forces_dead) noexcept
        : p_(p)
        , lend_(forces_dead) {}
    /// A scratch over the force array's storage (or of its own).
    Scratch force_area() const {
        return lend_ ? Scratch(scratch_bytes(p_.force.raw())) : Scratch();
    }
    /// A scratch over the torque array's storage (or of its own).
    Scratch torque_area() const {
        return lend_ ? Scratch(scratch_bytes(p_.torque.raw())) : Scratch();
    }
    /// The force and torque values are not kept (a permutation may skip them).
    bool forces_dead() const noexcept { return lend_; }

private:
    ParticleStore& p_;
    bool lend_;
};
} // namespace

void Engine::trim_heap() const {
    // Free heap stays resident otherwise, and the next peak (the widened contacts) stacks on
    // it; given back, it is faulted in again only when needed. On any number of ranks: the
    // rebuild's large temporaries lie in the dead force and torque arrays (Scratch) and the halo
    // plan's buffers take the blocks of the last plan's, so little is faulted in again.
    release_free_heap();
}

void Engine::rebuild() {
    // the live contacts as history entries (widened in place), to migrate with their balls
    rebuild_with(contacts_.widen(pairs_, store_), {.forces_dead = true});
}

void Engine::rebuild_with(HistoryList hist, RebuildOptions opt) {
    const RebuildArena arena(store_, opt.forces_dead);
    resize(store_, store_.n_owned); // drop ghosts
    contacts_.clear();

    if (opt.reorganise && cfg_.rebalance_every > 0 && decomp_.size() > 1 &&
        rebuilds_ % cfg_.rebalance_every == 0) {
        // one per ball, or (balance_by_time) this rank's compute seconds per owned ball since
        // the last rebalance: a slab on a slower core, or with costlier balls, gets fewer
        // (on every rank, or on none: the first rebalance has no timings yet)
        const bool by_time = timed_ && decomp_.comm().min(work_seconds_ > 0 ? 1 : 0) == 1;
        const Real per_ball = by_time && store_.n_owned > 0
                                  ? work_seconds_ / static_cast<Real>(store_.n_owned)
                                  : Real(1);
        work_seconds_ = 0;
        // positions and costs in the force array, the rebalance's own in the torque's, when
        // those are dead (5 arrays of 8 B a ball on the heap: 3.7 MB on a rank of Lethabo)
        Scratch in_force = arena.force_area();
        Scratch in_torque = arena.torque_area();
        const std::span<Real> z = in_force.take<Real>(store_.n_owned);
        const std::span<Real> cost = in_force.take<Real>(store_.n_owned);
        std::fill(cost.begin(), cost.end(), per_ball);
        for (std::size_t i = 0; i < store_.n_owned; ++i) z[i] = store_.position[i].z();
        // Slabs thinner than the cutoff still work (ghosts then come from two slabs away), so
        // the floor only stops a slab from vanishing when the charge is short.
        const Real floor = std::min(cutoff_, 0.5 * (cfg_.z_max - cfg_.z_min) / decomp_.size());
        decomp_.rebalance(z, cost, floor, parallel::SlabDecomposition::rebalance_tolerance,
                          &in_torque);
    }
    decomp_.migrate(store_, hist, /*sort_history=*/false); // entries are looked up by id below
    if (opt.reorganise && cfg_.sort_every > 0 && rebuilds_ % cfg_.sort_every == 0) {
        // the permutation and its check's marks in the torque array, the keys in the force
        // array, when those are dead (then the permutation leaves them as they are)
        Scratch in_torque = arena.torque_area();
        Scratch in_force = arena.force_area();
        const std::span<std::uint32_t> perm = in_torque.take<std::uint32_t>(store_.n_owned);
        neighbor::spatial_sort(store_, cutoff_, perm, in_force);
        neighbor::apply_permutation(store_, perm, in_torque, /*skip_forces=*/arena.forces_dead());
        trim_heap(); // the sort's keys when they had their own storage
    }

    // The ghosts are appended to the store by build_halo(), which grows it only when short, and
    // then by 1/16 more than it needs (resize_with_room). The old plan goes first: its message
    // buffers (about 190 KB each on a rank of Lethabo) are freed before the new plan's are made,
    // which then take the same blocks (made beside them, they left two holes at each rebuild).
    halo_.reset();
    halo_.emplace(decomp_.build_halo(store_, cutoff_));
    { // the cell list's bins and the packed copy (in the force array when it is dead), given
      // back at the build's end: not resident under the lookup below, nor until the next build
        Scratch in_force = arena.force_area();
        verlet_.build(store_, cfg_.skin, pairs_, opt.own_reference, &in_force);
    }
    ++rebuilds_;
    classify();

    // The lookup's temporaries below (the id map, the rows, the entries' places: about 2 MB on a
    // rank of a landing Lethabo charge) go into the force and torque arrays when those are dead
    // (a rebuild in a step: zero_forces() zeroes them next), one scratch each; else, and
    // when they do not fit, into storage of their own. On the heap they left free blocks that
    // stayed resident under the next rebuild's peak (docs/performance.md §5).
    Scratch in_torque = arena.torque_area();
    Scratch in_force = arena.force_area();

    // the history back onto the new pairs and wall records, by global id
    contacts_.restore(std::move(hist), pairs_, store_, in_torque, in_force);
    if (opt.own_reference) find_wall_candidates();
}

void Engine::find_wall_candidates() {
    wall_cand_.find(cfg_.wall_candidates, walls_.mill(), store_, verlet_.reference_positions(),
                    cfg_.skin, walls_.rotation(time_), contacts_.wall_records());
}

// ---------------------------------------------------------------------------------------------
EnergyState Engine::energy() const {
    Real normal = 0, tangential = 0;
    coefs_.visit([&](const auto& law, const auto& table) {
        const ParticleStore& p = store_;
        // the live ball-ball contacts with their states
        contacts_.slots().for_each_live([&](std::size_t k, std::int32_t slot) {
            const auto a = static_cast<std::size_t>(pairs_.a[k]);
            const auto b = static_cast<std::size_t>(pairs_.b[k]);
            const Vec3 d = p.position[b] - p.position[a];
            const Real dist = d.norm();
            const Real rsum = p.radius[a] + p.radius[b];
            if (dist >= rsum) return;
            const contact::ContactFrame f{
                d / dist, rsum - dist, p.radius[a] * p.radius[b] / rsum,
                mass_of(p, a) * mass_of(p, b) / (mass_of(p, a) + mass_of(p, b)), Vec3::Zero()};
            const auto& params = table(p.material[a], p.material[b]);
            const Real un = law.normal_energy(params, f);
            normal += un;
            tangential += law.stored_energy(params, f, contacts_.state(slot)) - un;
        });
        for (const auto& w : contacts_.wall_records()) {
            const auto i = static_cast<std::size_t>(w.ball);
            walls_.for_each_contact(
                p.position[i], p.radius[i], time_, [&](const geometry::WallContact& c) {
                    if (c.slot != w.slot) return;
                    const contact::ContactFrame f{c.normal, c.overlap, p.radius[i], mass_of(p, i),
                                                  Vec3::Zero()};
                    const auto& params = table(p.material[i], c.material);
                    const Real un = law.normal_energy(params, f);
                    normal += un;
                    tangential += law.stored_energy(params, f, w.state) - un;
                });
        }
    });
    // per rank, then summed: kinetic, potential, normal, tangential, impact, abrasion,
    // quadrature, drive work
    std::vector<Real> v{integrate::kinetic_energy(store_),
                        integrate::potential_energy(store_, cfg_.gravity),
                        normal,
                        tangential,
                        0.0,
                        0.0,
                        0.0,
                        tally_.ledger().drive_work};
    const Ledger& L = tally_.ledger();
    for (std::size_t k = 0; k < n_contact_kinds; ++k) {
        v[4] += L.impact[k];
        v[5] += L.abrasion[k];
        v[6] += L.quadrature[k];
    }
    decomp_.comm().sum_in_place(v);
    EnergyState e;
    e.kinetic = v[0];
    e.potential = v[1];
    e.stored = v[2] + v[3];
    e.stored_tangential = v[3];
    e.impact = v[4];
    e.abrasion = v[5];
    e.quadrature = v[6];
    e.drive_work = v[7];
    return e;
}

void Engine::restore(ParticleStore owned, HistoryList history, Real time, std::int64_t step,
                     std::int64_t rebuilds, const std::vector<Real>* bounds,
                     std::vector<Real>* rebuild_positions) {
    store_ = std::move(owned);
    store_.n_owned = store_.size();
    time_ = time;
    step_ = step;
    if (bounds) decomp_.set_bounds(*bounds);
    const bool exact =
        rebuild_positions != nullptr && rebuild_positions->size() == 3 * store_.n_owned;
    // build from the positions of the last rebuild, in the same order: swapped in and back out,
    // and then the Verlet list's reference positions (no copy of the positions while the lists
    // are built: two arrays of positions at the peak of a restore, not three)
    if (exact) store_.position.storage().swap(*rebuild_positions);
    rebuild_with(std::move(history), {.reorganise = !exact, .own_reference = !exact});
    if (exact) { // the owned positions back; the ghosts keep the positions they were built with
        std::vector<Real>& pos = store_.position.storage();
        std::vector<Real>& now = *rebuild_positions;
        const std::size_t owned3 = 3 * store_.n_owned;
        now.resize(pos.size());
        std::copy(pos.begin() + static_cast<std::ptrdiff_t>(owned3), pos.end(),
                  now.begin() + static_cast<std::ptrdiff_t>(owned3));
        pos.swap(now);
        now.resize(owned3); // the positions the list was built from, owned particles only
        verlet_.set_reference(std::move(now));
        now = std::vector<Real>();
        find_wall_candidates();
    }
    rebuilds_ = rebuilds;
}

} // namespace mw::sim
