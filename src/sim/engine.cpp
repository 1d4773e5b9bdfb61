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
    , law_(contact::make_law(cfg_.law))
    , walls_(std::move(walls))
    , decomp_(comm, cfg_.z_min, cfg_.z_max) {
    if (!(cfg_.dt > 0)) throw InputError("<engine>", "scene.dt", "must be > 0");
    // a part (ids given): this rank's particles of a list that the ranks hold between them
    if (ids != nullptr && ids->size() != init.size())
        throw std::invalid_argument("Engine: one id per particle of the part");
    const parallel::Comm& cm = decomp_.comm();
    const auto n_init = static_cast<std::int64_t>(init.size());
    const std::int64_t n_total = ids != nullptr ? cm.sum(n_init) : n_init;
    if (n_total == 0) throw InputError("<engine>", "particles", "the scene has no particles");
    // ids are the particles' places in the list, and history entries hold them in 32 bits
    if (n_total > std::int64_t{std::numeric_limits<HistoryId>::max()})
        throw InputError("<engine>", "particles",
                         fmt::format("{} particles; at most {} in one run", n_total,
                                     std::numeric_limits<HistoryId>::max()));
    // Every rank reduces the same list (r_min/r_max global without communication), or a part
    // of it (reduced over the ranks).
    Real r_min = min_radius(init), r_max = max_radius(init);
    if (ids != nullptr) {
        r_min = cm.min(r_min);
        r_max = cm.max(r_max);
    }
    if (!(r_min > 0)) throw InputError("<engine>", "particles.radius", "must be > 0");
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
        throw InputError("<engine>", fmt::format("particles.{}.material", bad),
                         "unknown material index");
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
    ledger_.init(cfg_.book, walls_.n_facets(), walls_.n_lifters());
    rebuild();
    compute_forces(); // forces at t = 0 for the first half step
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
    b += pairs_.a.bytes() + pairs_.b.bytes() + pair_slots_.bytes();
    b += contacts_.bytes() + free_slots_.capacity() * sizeof(std::int32_t);
    b += class_of_.capacity();
    b += verlet_.memory_bytes();
    b += (wall_prev_.capacity() + wall_next_.capacity()) * sizeof(WallRecord);
    return b;
}

// ---------------------------------------------------------------------------------------------
// The time step (DESIGN.md §1), top to bottom.
// ---------------------------------------------------------------------------------------------
void Engine::step() {
    // v(n+1/2), x(n+1), the half-skin test and the owned force/torque zeroed, in one pass
    work_begin();
    const int moved =
        integrate::first_half_step(store_, cfg_.dt, cfg_.gravity, verlet_.reference_positions(),
                                   verlet_.half_skin_limit2(), kick_table())
            ? 1
            : 0;
    work_end();
    time_ += cfg_.dt;
    ++step_;

    const int stop = (interrupt_ != nullptr && *interrupt_ != 0) ? 2 : 0;
    const int flags = decomp_.comm().max(moved | stop);
    if (flags & 2) interrupted_ = true;
    if (flags & 1) {
        rebuild();        // migrate, re-sort, new halo and lists; carries contact history
        compute_forces(); // F(n+1), dissipation and records
    } else {
        halo_->forward(store_);         // ghost positions and velocities
        compute_forces(store_.n_owned); // the owned force/torque are 0 already
    }

    work_begin();
    integrate::second_half(store_, cfg_.dt, cfg_.gravity, kick_table()); // v(n+1)
    work_end();
    if (recording_) {
        ledger_.rec_time += cfg_.dt;
        ++ledger_.rec_steps;
    }
}

void Engine::compute_forces(std::size_t zero_from) {
    const std::size_t n = store_.size();
    work_begin();
    std::fill(store_.force.raw().data() + 3 * zero_from, store_.force.raw().data() + 3 * n, 0.0);
    std::fill(store_.torque.raw().data() + 3 * zero_from, store_.torque.raw().data() + 3 * n, 0.0);
    ledger_.torque_now = 0;
    std::visit(
        [&](const auto& lt) {
            pair_forces(lt.first, lt.second);
            walls_.visit([&](const auto& w) { wall_forces(lt.first, lt.second, w); });
        },
        law_);
    work_end();
    halo_->reverse(store_); // ghost force, torque and ball energies back to their owners
    ledger_.drive_work += walls_.omega() * ledger_.torque_now * cfg_.dt;
    if (recording_) {
        ledger_.rec_drive_work += walls_.omega() * ledger_.torque_now * cfg_.dt;
        ledger_.rec_torque_time += ledger_.torque_now * cfg_.dt;
    }
}

template <class Law, class Table> void Engine::pair_forces(const Law& law, const Table& table) {
    if (class_table_ && classes_.size() == 1)
        pair_loop<PairConstants::one_class>(law, table);
    else if (class_table_)
        pair_loop<PairConstants::class_table>(law, table);
    else
        pair_loop<PairConstants::per_contact>(law, table);
}

namespace {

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
           std::int32_t n_cls, const Coef* coefs, contact::PairBatch& bt, std::size_t* lane_pair,
           int& m, std::size_t* ev, int& ne) noexcept {
    constexpr int B = contact::batch_size;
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

} // namespace

void Engine::book_size_classes(const contact::PairBatch& bt, const LocalIndex* lane_a,
                               const LocalIndex* lane_b, int m, bool by_class) {
    // half of each contact on each ball's size class (a ghost's half here, too), into two sets
    // of sums by the lane's parity (one set made each add wait for the one before it)
    const std::size_t n_sizes = ledger_.ball_impact.size();
    const std::vector<Real>& classes = cfg_.book.ball_classes;
    for (int i = 0; i < m; ++i) {
        const auto a = static_cast<std::size_t>(lane_a[i]);
        const auto b = static_cast<std::size_t>(lane_b[i]);
        const std::size_t sa = by_class ? static_cast<std::size_t>(size_class_of_[class_of_[a]])
                                        : nearest_ball_class(classes, store_.radius[a]);
        const std::size_t sb = by_class ? static_cast<std::size_t>(size_class_of_[class_of_[b]])
                                        : nearest_ball_class(classes, store_.radius[b]);
        Real* imp = size_sums_.data() + static_cast<std::size_t>(i & 1) * 2 * n_sizes;
        Real* abr = imp + n_sizes;
        imp[sa] += 0.5 * bt.d_impact[i];
        imp[sb] += 0.5 * bt.d_impact[i];
        abr[sa] += 0.5 * bt.d_abrasion[i];
        abr[sb] += 0.5 * bt.d_abrasion[i];
    }
}

/// The ball-ball contacts of the pair list, a batch at a time (contact/batch.hpp): listed pairs
/// are tested in list order; touching ones are gathered into the lanes of a PairBatch, which is
/// evaluated by the vectorised law and then scattered back in list order. Every force, torque and
/// energy is summed in the same order as a one-pair-at-a-time loop, so the result is the same.
template <PairConstants Mode, class Law, class Table>
void Engine::pair_loop(const Law& law, const Table& table) {
    constexpr bool ByClass = Mode != PairConstants::per_contact;
    using Coef = PairCoef<Law>;
    constexpr int B = contact::batch_size;
    ParticleStore& p = store_;
    const Real dt = cfg_.dt;
    const bool rec = recording_;
    const bool book_balls = rec && cfg_.book.ball_energies;
    // Ball wear per size class: with one class, the loop's totals (no work per contact); with
    // several, per contact into two sets of sums by the lane's parity (one set made each add
    // wait for the one before it on the same sum: 1.5-2.5 % of a recorded Lethabo step)
    const std::size_t n_sizes = ledger_.ball_impact.size();
    const bool book_sizes = rec && n_sizes > 1;
    if (book_sizes) size_sums_.assign(4 * n_sizes, 0.0);
    const bool spectra = rec && cfg_.book.spectra;
    Real d_imp = 0, d_abr = 0, d_spr = 0, max_ratio = max_overlap_ratio_;
    const Coef* class_coefs = nullptr;
    if constexpr (ByClass) class_coefs = std::get<std::vector<Coef>>(pair_coef_).data();
    const auto n_cls = static_cast<std::int32_t>(classes_.size());
    const std::uint8_t* cls = class_of_.data();
    const Real* x = p.position.raw().data();
    const Real* v = p.velocity.raw().data();
    const Real* w = p.omega.raw().data();
    Real* f = p.force.raw().data();
    Real* t = p.torque.raw().data();
    const LocalIndex* pa = pairs_.a.data();
    const LocalIndex* pb = pairs_.b.data();
    neighbor::PairSlots& slots = pair_slots_;
    const std::size_t np = pairs_.size();

    contact::PairBatch bt;           // the lanes (about 19 KB, in L1)
    LocalIndex lane_a[B], lane_b[B]; // the pair of each lane
    std::int32_t lane_slot[B];       // its entry in contacts_
    Coef lane_coef[ByClass ? 1 : B]; // per-lane constants without a class table
    int m = 0;                       // lanes filled
    bool uniform = true;             // all lanes share bt.coef[0]
    const auto flush = [&] {
        contact::evaluate_batch(law, ByClass ? class_coefs : lane_coef, bt, m, uniform, dt);
        for (int i = 0; i < m; ++i) {
            const auto a = static_cast<std::size_t>(lane_a[i]);
            const auto b = static_cast<std::size_t>(lane_b[i]);
            for (int q = 0; q < 3; ++q) {
                f[3 * a + q] += bt.f[q][i];
                f[3 * b + q] -= bt.f[q][i];
                t[3 * a + q] += bt.ta[q][i];
                t[3 * b + q] += bt.tb[q][i];
            }
            contacts_[static_cast<std::size_t>(lane_slot[i])] = bt.state(i);
            d_imp += bt.d_impact[i];
            d_abr += bt.d_abrasion[i];
            d_spr += bt.d_spring[i];
            if (book_balls) {
                p.e_impact[a] += 0.5 * bt.d_impact[i];
                p.e_impact[b] += 0.5 * bt.d_impact[i];
                p.e_abrasion[a] += 0.5 * bt.d_abrasion[i];
                p.e_abrasion[b] += 0.5 * bt.d_abrasion[i];
            }
            max_ratio = std::max(max_ratio, bt.ratio[i]);
        }
        if (book_sizes) [[unlikely]]
            book_size_classes(bt, lane_a, lane_b, m, ByClass);
        m = 0;
        uniform = true;
    };

    // A collision event starts or ends (the rare case): book it and give or take the slot.
    const auto event = [&](std::size_t k) {
        if (slots.live(k)) { // ended
            bool reusable = false;
            const std::int32_t s = slots.end(k, reusable);
            ContactState& st = contacts_[static_cast<std::size_t>(s)];
            if (spectra) {
                ledger_.spectrum_ball_ball.add(st.impact);
                ++ledger_.events_ball_ball;
            }
            st = ContactState{};
            if (reusable) free_slots_.push_back(s); // a numbered slot stays the pair's
            return;
        }
        // a new contact (its ids are the pair's: id[a] < id[b]): the pair's own slot when the
        // last rebuild numbered it, else a free one
        if (slots.begin(k) >= 0) return;
        std::int32_t s;
        if (free_slots_.empty()) {
            s = static_cast<std::int32_t>(contacts_.size());
            contacts_.push_back(ContactState{});
        } else {
            s = free_slots_.back();
            free_slots_.pop_back();
        }
        slots.take(k, s);
    };

    std::size_t lane_pair[B]; // pass 1 -> pass 2: the listed pair of each touching lane
    std::size_t ev[B];        // pass 1: the pairs whose collision event starts or ends
    m = 0;
    slots.sweep_begin(); // the pairs once each, in list order (events, then lanes, by batch)
    for (std::size_t k = 0; k < np;) {
        int ne = 0;
        k = scan_pairs<Mode>(k, np, pa, pb, x, p.radius.data(), slots.live_words(), cls, n_cls,
                             class_coefs, bt, lane_pair, m, ev, ne);
        for (int e = 0; e < ne; ++e) event(ev[e]); // in list order, as the slots are reused
        if (m < B && k < np) continue;             // the batch is not full yet
        if (m == 0) continue;
        // Pass 2: the rest of each touching pair into its lane.
        for (int i = 0; i < m; ++i) {
            const std::size_t kk = lane_pair[i];
            const auto a = static_cast<std::size_t>(pa[kk]);
            const auto b = static_cast<std::size_t>(pb[kk]);
            if constexpr (!ByClass) {
                lane_coef[i] =
                    contact::ball_pair_coef(law, table(p.material[a], p.material[b]), p.radius[a],
                                            p.radius[b], mass_of(p, a), mass_of(p, b), dt);
                bt.coef[i] = i;
            }
            for (int q = 0; q < 3; ++q) {
                bt.va[q][i] = v[3 * a + q];
                bt.wa[q][i] = w[3 * a + q];
                bt.vb[q][i] = v[3 * b + q];
                bt.wb[q][i] = w[3 * b + q];
            }
            const std::int32_t s = slots.lane_slot(kk);
            bt.set_state(i, contacts_[static_cast<std::size_t>(s)]);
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
    if (rec && n_sizes == 1) {
        ledger_.ball_impact[0] += d_imp;
        ledger_.ball_abrasion[0] += d_abr;
    } else if (book_sizes) {
        const Real* sum = size_sums_.data();
        for (std::size_t k = 0; k < n_sizes; ++k) {
            ledger_.ball_impact[k] += sum[k] + sum[2 * n_sizes + k];
            ledger_.ball_abrasion[k] += sum[n_sizes + k] + sum[3 * n_sizes + k];
        }
    }
    ledger_.impact[kind_ball_ball] += d_imp;
    ledger_.abrasion[kind_ball_ball] += d_abr;
    ledger_.spring_work += d_spr;
    if (rec) {
        ledger_.rec_impact[kind_ball_ball] += d_imp;
        ledger_.rec_abrasion[kind_ball_ball] += d_abr;
    }
    max_overlap_ratio_ = max_ratio;
}

void Engine::classify() {
    const std::size_t n = store_.size();
    class_of_.resize(n);
    const std::size_t before = classes_.size();
    class_table_ = true;
    std::size_t last = 0; // neighbours in store order mostly share a class
    for (std::size_t i = 0; i < n && class_table_; ++i) {
        const Real r = store_.radius[i], m = mass_of(store_, i);
        const TypeId mat = store_.material[i];
        const auto same = [&](const BallClass& c) {
            return c.radius == r && c.mass == m && c.material == mat;
        };
        if (last < classes_.size() && same(classes_[last])) {
            class_of_[i] = static_cast<std::uint8_t>(last);
            continue;
        }
        std::size_t c = 0;
        while (c < classes_.size() && !same(classes_[c])) ++c;
        if (c == classes_.size()) {
            if (c == max_classes) {
                class_table_ = false; // a continuous size distribution: constants per contact
                break;
            }
            classes_.push_back({r, m, mat});
        }
        class_of_[i] = static_cast<std::uint8_t>(c);
        last = c;
    }
    if (!class_table_ || classes_.size() == before) return;
    const std::size_t nc = classes_.size();
    // the kicks' factors per class, with the integrator's operations (h = dt / 2)
    kick_hm_.resize(nc);
    kick_hi_.resize(nc);
    for (std::size_t c = 0; c < nc; ++c) {
        const integrate::KickFactors k =
            integrate::kick_factors(cfg_.dt / 2, classes_[c].mass, classes_[c].radius);
        kick_hm_[c] = k.hm;
        kick_hi_[c] = k.hi;
    }
    // the size class of each ball class (ball wear, Bookkeeping::ball_classes)
    size_class_of_.resize(nc);
    for (std::size_t c = 0; c < nc && !cfg_.book.ball_classes.empty(); ++c)
        size_class_of_[c] = static_cast<std::int32_t>(
            nearest_ball_class(cfg_.book.ball_classes, classes_[c].radius));
    std::visit(
        [&](const auto& lt) {
            using Law = std::decay_t<decltype(lt.first)>;
            using Coef = PairCoef<Law>;
            std::vector<Coef>& t = pair_coef_.template emplace<std::vector<Coef>>(nc * nc);
            for (std::size_t ca = 0; ca < nc; ++ca)
                for (std::size_t cb = 0; cb < nc; ++cb) {
                    const BallClass &A = classes_[ca], &B = classes_[cb];
                    t[ca * nc + cb] =
                        contact::ball_pair_coef(lt.first, lt.second(A.material, B.material),
                                                A.radius, B.radius, A.mass, B.mass, cfg_.dt);
                }
            const std::size_t nm = cfg_.law.materials.size();
            auto& wt = wall_coef_.template emplace<std::vector<typename Law::Coef>>(nc * nm);
            for (std::size_t ca = 0; ca < nc; ++ca)
                for (std::size_t w = 0; w < nm; ++w) {
                    const BallClass& A = classes_[ca];
                    wt[ca * nm + w] = lt.first.coef(lt.second(A.material, static_cast<TypeId>(w)),
                                                    A.radius, A.mass, cfg_.dt);
                }
        },
        law_);
}

template <class Law, class Table, class WallSet>
void Engine::wall_forces(const Law& law, const Table& table, const WallSet& ws) {
    constexpr bool is_mill = std::is_same_v<WallSet, MillWalls>;
    constexpr int B = contact::batch_size;
    using Coef = typename Law::Coef;
    ParticleStore& p = store_;
    const Real dt = cfg_.dt;
    const bool rec = recording_;
    const bool book_balls = rec && cfg_.book.ball_energies;
    // per size class; with one class the loop's sums (w_imp, w_abr), booked at its end
    const bool book_sizes = rec && ledger_.ball_impact.size() > 1;
    const bool book_one_size = rec && ledger_.ball_impact.size() == 1;
    Real w_imp = 0, w_abr = 0;
    const bool book_facets = rec && cfg_.book.facet_energies;
    const bool spectra = rec && cfg_.book.spectra;
    const bool lifter_forces = rec && ledger_.n_lifters > 0;
    Real rotation = 0, omega = 0;
    if constexpr (is_mill) {
        rotation = ws.rotation0 + ws.omega * time_;
        omega = ws.omega;
        if (lifter_forces) {
            std::fill(ledger_.lifter_fn_now.begin(), ledger_.lifter_fn_now.end(), 0.0);
            std::fill(ledger_.lifter_ft_now.begin(), ledger_.lifter_ft_now.end(), 0.0);
            std::fill(ledger_.lifter_contacts_now.begin(), ledger_.lifter_contacts_now.end(), 0);
        }
    }
    const Coef* wall_coefs =
        class_table_ ? std::get<std::vector<Coef>>(wall_coef_).data() : nullptr;
    const std::size_t n_mat = cfg_.law.materials.size();
    const std::uint8_t* cls = class_of_.data();
    Real torque = 0;
    Real max_ratio = max_overlap_ratio_;
    wall_next_.clear();
    bool all = true;
    if constexpr (is_mill) {
        // the liner changed since the rebuild (a wear step): the candidates again
        if (ws.liner.revision() != wall_cand_revision_ ||
            !(std::abs(rotation - wall_cand_rotation_) <= wall_cand_window_))
            find_wall_candidates();
        all = wall_cand_all_;
    }

    // The contacts are found ball by ball and gathered into the lanes of a WallBatch; the law
    // runs on a full batch at once (contact/batch.hpp), and the forces, torques and energies are
    // then summed in contact order: the same sums as one contact at a time.
    contact::WallBatch wb;
    struct Lane {
        std::size_t ball, record; // the ball and its wall_next_ entry
        int facet;
        geometry::WallKind kind;
        Vec3 point;
    };
    std::array<Lane, B> lanes;
    std::array<Coef, B> lane_coef; // without a class table: the constants per contact
    int m = 0;
    const auto flush = [&] {
        if (m == 0) return;
        bool uniform = wall_coefs != nullptr;
        for (int q = 1; q < m && uniform; ++q) uniform = wb.coef[q] == wb.coef[0];
        contact::evaluate_wall_batch(law, wall_coefs != nullptr ? wall_coefs : lane_coef.data(), wb,
                                     m, uniform, dt);
        for (int q = 0; q < m; ++q) {
            const Lane& ln = lanes[static_cast<std::size_t>(q)];
            const std::size_t i = ln.ball;
            const Vec3 force(wb.f[0][q], wb.f[1][q], wb.f[2][q]);
            const Vec3 normal(wb.n[0][q], wb.n[1][q], wb.n[2][q]);
            const Real radius = p.radius[i];
            const Vec3 lever = radius * normal;
            p.force[i] += force;
            p.torque[i] += lever.cross(force);
            const auto kind = static_cast<std::size_t>(kind_index(ln.kind));
            ledger_.impact[kind] += wb.d_impact[q];
            ledger_.abrasion[kind] += wb.d_abrasion[q];
            ledger_.spring_work += wb.d_spring[q];
            if (rec) {
                ledger_.rec_impact[kind] += wb.d_impact[q];
                ledger_.rec_abrasion[kind] += wb.d_abrasion[q];
            }
            if (book_balls) {
                p.e_impact[i] += wb.d_impact[q];
                p.e_abrasion[i] += wb.d_abrasion[q];
            }
            if (book_one_size) {
                w_imp += wb.d_impact[q];
                w_abr += wb.d_abrasion[q];
            } else if (book_sizes) {
                const std::size_t sz =
                    wall_coefs != nullptr ? static_cast<std::size_t>(size_class_of_[cls[i]])
                                          : nearest_ball_class(cfg_.book.ball_classes, p.radius[i]);
                ledger_.ball_impact[sz] += wb.d_impact[q];
                ledger_.ball_abrasion[sz] += wb.d_abrasion[q];
            }
            if (book_facets && ln.facet >= 0) {
                ledger_.facet_impact[static_cast<std::size_t>(ln.facet)] += wb.d_impact[q];
                ledger_.facet_abrasion[static_cast<std::size_t>(ln.facet)] += wb.d_abrasion[q];
            }
            if constexpr (is_mill) {
                if (ln.kind != geometry::WallKind::static_mesh) {
                    // T = -sum (x_c x F_ball->wall) . z = sum (x_c x F_on_ball) . z
                    torque += ln.point.x() * force.y() - ln.point.y() * force.x();
                }
                if (lifter_forces && ln.kind == geometry::WallKind::lifter) {
                    // the force of the balls on lifter k, summed in the lab frame (x, y); it is
                    // projected onto the lifter's frame once per step below
                    const auto k = static_cast<std::size_t>(ws.liner.lifter_of(ln.facet));
                    ledger_.lifter_fn_now[k] -= force.x();
                    ledger_.lifter_ft_now[k] -= force.y();
                    ++ledger_.lifter_contacts_now[k];
                }
            }
            max_ratio = std::max(max_ratio, wb.overlap[q] / radius);
            wall_next_[ln.record].state = wb.state(q);
        }
        m = 0;
    };

    const std::size_t n_visit = all ? p.n_owned : wall_cand_.size();
    std::size_t cursor = 0; // wall_prev_ is sorted by ball
    // The candidates are scattered through the store (the balls at the walls): their data is
    // fetched a few candidates ahead, else every candidate waits for its position.
    constexpr std::size_t ahead = 8;
    for (std::size_t u = 0; u < n_visit; ++u) {
        const std::size_t i = all ? u : static_cast<std::size_t>(wall_cand_[u].ball);
        const auto li = static_cast<LocalIndex>(i);
        if (!all && u + ahead < n_visit) {
            const auto j = static_cast<std::size_t>(wall_cand_[u + ahead].ball);
            __builtin_prefetch(p.position.raw().data() + 3 * j);
            __builtin_prefetch(p.velocity.raw().data() + 3 * j);
            __builtin_prefetch(p.omega.raw().data() + 3 * j);
            __builtin_prefetch(p.radius.data() + j);
        }
        const std::size_t prev_begin = cursor;
        while (cursor < wall_prev_.size() && wall_prev_[cursor].ball == li) ++cursor;
        const std::size_t prev_end = cursor;
        const std::size_t next_begin = wall_next_.size();
        const Vec3 x = p.position[i];
        const Real radius = p.radius[i];
        auto on_contact = [&](const geometry::WallContact& c) {
            ContactState st{};
            for (std::size_t q = prev_begin; q < prev_end; ++q)
                if (wall_prev_[q].slot == c.slot) {
                    st = wall_prev_[q].state;
                    break;
                }
            const Vec3 lever = radius * c.normal;
            const Vec3 vb = p.velocity[i] + p.omega[i].cross(lever);
            const Vec3 v_rel = c.wall_velocity - vb;
            // the constants of this ball class against this wall material, precomputed
            // (classify()), or the same values computed here
            if (wall_coefs != nullptr) {
                wb.coef[m] = static_cast<std::int32_t>(std::size_t{cls[i]} * n_mat + c.material);
            } else {
                lane_coef[static_cast<std::size_t>(m)] =
                    law.coef(table(p.material[i], c.material), radius, mass_of(p, i), dt);
                wb.coef[m] = m;
            }
            for (int q = 0; q < 3; ++q) {
                wb.n[q][m] = c.normal[q];
                wb.v[q][m] = v_rel[q];
            }
            wb.overlap[m] = c.overlap;
            wb.set_state(m, st);
            lanes[static_cast<std::size_t>(m)] = {i, wall_next_.size(), c.facet, c.kind, c.point};
            wall_next_.push_back({li, c.slot, st});
            if (++m == B) flush();
        };
        if constexpr (is_mill) {
            const liner::LifterLookup lookup =
                all ? liner::LifterLookup::all()
                    : liner::LifterLookup::listed(
                          std::span<const int>(wall_runs_.data() + wall_cand_[u].run_begin,
                                               wall_cand_[u].run_end - wall_cand_[u].run_begin));
            ws.liner.for_each_contact(x, radius, rotation, omega, on_contact, lookup);
        } else {
            ws.for_each_contact(x, radius, on_contact);
        }
        // Contacts of this ball that ended this step: collision events for the spectra.
        if (spectra) {
            for (std::size_t q = prev_begin; q < prev_end; ++q) {
                bool alive = false;
                for (std::size_t s = next_begin; s < wall_next_.size(); ++s)
                    alive = alive || wall_next_[s].slot == wall_prev_[q].slot;
                if (!alive) {
                    ledger_.spectrum_ball_wall.add(wall_prev_[q].state.impact);
                    ++ledger_.events_ball_wall;
                }
            }
        }
    }
    flush();
    // each ball's records in slot order: the state does not depend on query order
    for (std::size_t b0 = 0; b0 < wall_next_.size();) {
        std::size_t b1 = b0 + 1;
        for (; b1 < wall_next_.size() && wall_next_[b1].ball == wall_next_[b0].ball; ++b1) {
            for (std::size_t w = b1; w > b0 && wall_next_[w - 1].slot > wall_next_[w].slot; --w)
                std::swap(wall_next_[w - 1], wall_next_[w]);
        }
        b0 = b1;
    }
    wall_prev_.swap(wall_next_);
    if (book_one_size) {
        ledger_.ball_impact[0] += w_imp;
        ledger_.ball_abrasion[0] += w_abr;
    }
    ledger_.torque_now += torque;
    max_overlap_ratio_ = max_ratio;
    if constexpr (is_mill) {
        if (lifter_forces) {
            for (int k = 0; k < ledger_.n_lifters; ++k) {
                // the lifter's frame at its centre angle: normal = radially outward,
                // tangential = against the motion
                const auto uk = static_cast<std::size_t>(k);
                const Real th = lifter_centre_angle(ws.liner, k, rotation);
                const Real fx = ledger_.lifter_fn_now[uk], fy = ledger_.lifter_ft_now[uk];
                ledger_.lifter_fn_now[uk] = -fx * std::sin(th) + fy * std::cos(th);
                ledger_.lifter_ft_now[uk] = fx * std::cos(th) + fy * std::sin(th);
                Real deg = std::fmod(th * 180.0 / pi, 360.0);
                if (deg < 0) deg += 360.0;
                const auto bin = std::min<std::size_t>(static_cast<std::size_t>(deg), 359);
                const std::size_t at = static_cast<std::size_t>(k) * 360 + bin;
                ledger_.lifter_fn_sum[at] += ledger_.lifter_fn_now[static_cast<std::size_t>(k)];
                ledger_.lifter_ft_sum[at] += ledger_.lifter_ft_now[static_cast<std::size_t>(k)];
                ++ledger_.lifter_samples[at];
                ledger_.lifter_contacts[at] +=
                    ledger_.lifter_contacts_now[static_cast<std::size_t>(k)];
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Rebuild: history out, migrate, sort, halo, lists, history in.
// ---------------------------------------------------------------------------------------------
std::vector<HistoryEntry> Engine::history() const {
    std::vector<HistoryEntry> h;
    h.reserve(contacts_.size() - free_slots_.size() + wall_prev_.size());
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
/// A scratch in field f's storage when its values are dead (Engine::rebuild_with's
/// `forces_dead`), else one whose arrays have storage of their own.
Scratch scratch_in(Field3& f, bool dead) {
    return dead ? Scratch(scratch_bytes(f.raw())) : Scratch();
}
} // namespace

void Engine::release_rebuild_temporaries() const {
    // Free heap stays resident otherwise, and the next peak (the widened contacts) stacks on
    // it; given back, it is faulted in again only when needed. On any number of ranks: the
    // rebuild's large temporaries lie in the dead force and torque arrays (Scratch) and the halo
    // plan's buffers take the blocks of the last plan's, so little is faulted in again. (While
    // they came from the heap, these trims made the step of a 2-rank run 2.5 % slower, and
    // were made on 1 rank only: docs/performance.md §5, "Ninth" and "Fifteenth session".)
    release_free_heap();
}

void Engine::rebuild() {
    check_health();
    release_rebuild_temporaries(); // the last rebuild's: not resident beside the widening below
    // The live contacts leave contacts_ without a copy: its entries are widened in place into
    // history entries (a mapped array grows without a copy), then each listed pair writes its
    // ids into its contact's entry (no map from entry to pair beside them: 4 B per contact at
    // the peak of a landing charge, docs/performance.md §5). A freed entry has no live pair; it
    // keeps owner -1 and is dropped, with the wall records appended in the same form.
    HistoryList hist =
        std::move(contacts_).widen_into<HistoryEntry>([](std::size_t, const ContactState& st) {
            return HistoryEntry{-1, -1, st};
        });
    pair_slots_.for_each_live([&](std::size_t k, std::int32_t s) {
        HistoryEntry& h = hist[static_cast<std::size_t>(s)];
        h.owner = static_cast<HistoryId>(store_.id[static_cast<std::size_t>(pairs_.a[k])]);
        h.partner = static_cast<HistoryId>(store_.id[static_cast<std::size_t>(pairs_.b[k])]);
    });
    hist.erase(
        std::remove_if(hist.begin(), hist.end(), [](const HistoryEntry& h) { return h.owner < 0; }),
        hist.end());
    // rebuild_with() leaves room for the wall records; more room only when it is short (an
    // exact reserve would copy the whole array again at the next rebuild)
    const std::size_t need = hist.size() + wall_prev_.size();
    if (need > hist.capacity()) hist.reserve(need + need / 8);
    for (const auto& w : wall_prev_) hist.push_back(wall_entry(w));
    rebuild_with(std::move(hist), true, true, /*forces_dead=*/true);
}

void Engine::rebuild_with(HistoryList hist, bool reorganise, bool own_reference, bool forces_dead) {
    resize(store_, store_.n_owned); // drop ghosts
    wall_prev_.clear();
    contacts_.clear();
    free_slots_.clear();

    if (reorganise && cfg_.rebalance_every > 0 && decomp_.size() > 1 &&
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
        Scratch in_force = scratch_in(store_.force, forces_dead);
        Scratch in_torque = scratch_in(store_.torque, forces_dead);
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
    if (reorganise && cfg_.sort_every > 0 && rebuilds_ % cfg_.sort_every == 0) {
        // the permutation and its check's marks in the torque array, the keys in the force
        // array, when those are dead (then the permutation leaves them as they are)
        Scratch in_torque = scratch_in(store_.torque, forces_dead);
        Scratch in_force = scratch_in(store_.force, forces_dead);
        const std::span<std::uint32_t> perm = in_torque.take<std::uint32_t>(store_.n_owned);
        neighbor::spatial_sort(store_, cutoff_, perm, in_force);
        neighbor::apply_permutation(store_, perm, in_torque, /*skip_forces=*/forces_dead);
        release_rebuild_temporaries(); // the sort's keys when they had their own storage
    }

    // The ghosts are appended to the store by build_halo(), which grows it only when short, and
    // then by 1/16 more than it needs (resize_with_room). The old plan goes first: its message
    // buffers (about 190 KB each on a rank of Lethabo) are freed before the new plan's are made,
    // which then take the same blocks (made beside them, they left two holes at each rebuild).
    halo_.reset();
    halo_.emplace(decomp_.build_halo(store_, cutoff_));
    { // the cell list's bins and the packed copy (in the force array when it is dead), given
      // back at the build's end: not resident under the lookup below, nor until the next build
        Scratch in_force = scratch_in(store_.force, forces_dead);
        verlet_.build(store_, cfg_.skin, pairs_, own_reference, &in_force);
    }
    ++rebuilds_;
    classify();

    // The lookup's temporaries below (the id map, the rows, the entries' places: about 2 MB on a
    // rank of a landing Lethabo charge) go into the force and torque arrays when those are dead
    // (a rebuild in a step: compute_forces() zeroes them next), one scratch each; else, and
    // when they do not fit, into storage of their own. On the heap they left free blocks that
    // stayed resident under the next rebuild's peak (docs/performance.md §5).
    Scratch in_torque = scratch_in(store_.torque, forces_dead);
    Scratch in_force = scratch_in(store_.force, forces_dead);

    // History back in, by global id, in O(entries): each entry's owner id becomes its owner's
    // local index (-1: not owned here, which cannot be), through a dense map of the owned ids
    // over their range (on many ranks a slab's ids are a part of 0..N-1). Ball-ball partners
    // are then found through a per-owner list that each new pair (owner a, partner b) scans.
    const std::size_t n_owned = store_.n_owned;
    {
        StoreId id_lo = std::numeric_limits<StoreId>::max(), id_hi = -1;
        for (std::size_t i = 0; i < n_owned; ++i) {
            id_lo = std::min(id_lo, store_.id[i]);
            id_hi = std::max(id_hi, store_.id[i]);
        }
        const std::span<std::int32_t> local_of_id = in_torque.take<std::int32_t>(
            n_owned > 0 ? static_cast<std::size_t>(id_hi - id_lo) + 1 : 0);
        std::fill(local_of_id.begin(), local_of_id.end(), -1);
        for (std::size_t i = 0; i < n_owned; ++i)
            local_of_id[static_cast<std::size_t>(store_.id[i] - id_lo)] =
                static_cast<std::int32_t>(i);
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
    // advances it to o's end: row[o] is then o's start (no cursor or owner array beside it; the
    // peak of a restore, docs/performance.md §5).
    const std::size_t n_hist = hist.size();
    const std::span<std::int32_t> row = in_force.take<std::int32_t>(n_owned + 2);
    const std::span<std::int32_t> entry = in_force.take<std::int32_t>(n_hist);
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
    // targets (no array of targets beside the entries: 4 B per contact, docs/performance.md §5).
    pair_slots_.reset(pairs_.size());
    std::int32_t live = 0;
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        const auto a = static_cast<std::size_t>(pairs_.a[k]);
        const GlobalId partner = store_.id[static_cast<std::size_t>(pairs_.b[k])];
        for (std::int32_t q = row[a]; q < row[a + 1]; ++q) {
            HistoryEntry& h = hist[static_cast<std::size_t>(entry[static_cast<std::size_t>(q)])];
            if (h.partner == partner && h.owner >= 0) {
                h.owner = -2 - live++;
                pair_slots_.number(k); // ascending k: its slot is the entry's new place
                break;
            }
        }
    }
    pair_slots_.finish_numbering();
    // entries of no listed pair (none in a run: a touching pair is always listed) go last,
    // those of an owner that is not here (-1) with them
    std::int32_t next = live;
    for (auto& h : hist)
        if (h.owner >= -1) h.owner = -2 - next++;
    // The rows have done their work: `entry` now holds each entry's place, a compact array, so
    // that each step of a cycle knows the next before the entry it moves arrives (read from the
    // entries, the steps wait on each other: rebuild_with took 1.7 times as long).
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
    // the wall records rebuild() appends. The array is a PodArray: room is address space until a
    // contact is written there, and it grows without a copy. Its pages past the narrowed states
    // stay mapped: the next rebuild widens into them again (given back, every rebuild faulted
    // them in anew: 5 % of a Lethabo step, docs/performance.md §5).
    hist.reserve(static_cast<std::size_t>(live) + static_cast<std::size_t>(live) / 8 +
                 2 * wall_prev_.size());
    contacts_ = std::move(hist).narrow_into<ContactState>(
        [](std::size_t, const HistoryEntry& h) { return h.state; });
    if (own_reference) find_wall_candidates();
}

void Engine::find_wall_candidates() {
    wall_cand_.clear(); // keeps its capacity: found again every few steps
    wall_runs_.clear();
    const MillWalls* m = walls_.mill();
    const std::size_t n = store_.n_owned;
    const std::vector<Real>& ref = verlet_.reference_positions();
    wall_cand_all_ = !cfg_.wall_candidates || m == nullptr ||
                     m->liner.static_walls().n_meshes() > 0 || ref.size() != 3 * n;
    if (wall_cand_all_) return;
    const liner::MillLiner& liner = m->liner;
    wall_cand_revision_ = liner.revision();
    const Real free = liner.wall_free_radius(), len = liner.length(), shell = liner.radius();
    // half a skin (the most a ball moves before the next rebuild) and a margin for rounding
    const Real h = 0.5 * cfg_.skin * (1 + 1e-6) + 1e-9 * (free + len);
    // the lifters' reach is checked for a window of rotation that they turn through while a
    // ball at the shell moves half a skin (then the candidates are found again)
    wall_cand_rotation_ = walls_.rotation(time_);
    wall_cand_window_ = 0.5 * cfg_.skin / liner.radius();
    // Each ball's runs are made in a scratch array and appended while they fit: the runs' array
    // is never grown by doubling (the steps it frees raised glibc's mmap threshold and left 1-3 MB
    // of holes in the heap of a resumed Lethabo run, docs/performance.md §5). When they do not
    // fit, the search goes on counting, the array is made for the total and a quarter more, and
    // the search is made again. Returns 0, or the total that did not fit.
    std::vector<int> scratch;
    const auto search = [&]() -> std::size_t {
        wall_cand_.clear();
        wall_runs_.clear();
        bool fits = true;
        std::size_t total = 0;
        std::size_t cursor = 0; // wall_prev_ is sorted by ball
        for (std::size_t i = 0; i < n; ++i) {
            while (cursor < wall_prev_.size() &&
                   static_cast<std::size_t>(wall_prev_[cursor].ball) < i)
                ++cursor;
            const bool record = cursor < wall_prev_.size() &&
                                static_cast<std::size_t>(wall_prev_[cursor].ball) == i;
            const Vec3 c(ref[3 * i], ref[3 * i + 1], ref[3 * i + 2]);
            const Real r = store_.radius[i];
            const Real rho = std::sqrt(c.x() * c.x() + c.y() * c.y());
            const bool shell_zone = !(rho + h < free - r);
            const bool ends = !(c.z() - h > r && len - c.z() - h > r);
            if (!shell_zone && !record && !ends) continue;
            // the lifter triangles it may touch before the candidates are found again
            scratch.clear();
            if (shell_zone &&
                liner.lifter_reachable(c, r, h, wall_cand_rotation_, wall_cand_window_))
                liner.lifter_candidates(c, r, h, wall_cand_rotation_, wall_cand_window_, scratch);
            total += scratch.size();
            fits = fits && wall_runs_.size() + scratch.size() <= wall_runs_.capacity();
            if (!fits) continue;
            // in the lifters' band but out of their reach and of the shell's (between two
            // lifters, nearer the axis than one radius off the shell): nothing to touch either;
            // a ball with a wall record is visited all the same (its contact's end is an event)
            if (!record && scratch.empty() && !ends && rho + h < shell - r) continue;
            const auto run_begin = static_cast<std::uint32_t>(wall_runs_.size());
            wall_runs_.insert(wall_runs_.end(), scratch.begin(), scratch.end());
            wall_cand_.push_back({static_cast<LocalIndex>(i), run_begin,
                                  static_cast<std::uint32_t>(wall_runs_.size())});
        }
        return fits ? 0 : total;
    };
    if (const std::size_t need = search(); need > 0) {
        std::vector<int>().swap(wall_runs_);
        wall_runs_.reserve(need + need / 4);
        search();
    }
}

// ---------------------------------------------------------------------------------------------
EnergyState Engine::energy() const {
    Real stored = 0;
    std::visit(
        [&](const auto& lt) {
            const auto& law = lt.first;
            const auto& table = lt.second;
            const ParticleStore& p = store_;
            for (std::size_t k = 0; k < pairs_.size(); ++k) {
                if (!pair_slots_.live(k)) continue;
                const auto a = static_cast<std::size_t>(pairs_.a[k]);
                const auto b = static_cast<std::size_t>(pairs_.b[k]);
                const Vec3 d = p.position[b] - p.position[a];
                const Real dist = d.norm();
                const Real rsum = p.radius[a] + p.radius[b];
                if (dist >= rsum) continue;
                const contact::ContactFrame f{
                    d / dist, rsum - dist, p.radius[a] * p.radius[b] / rsum,
                    mass_of(p, a) * mass_of(p, b) / (mass_of(p, a) + mass_of(p, b)), Vec3::Zero()};
                stored += law.normal_energy(table(p.material[a], p.material[b]), f);
            }
            for (const auto& w : wall_prev_) {
                const auto i = static_cast<std::size_t>(w.ball);
                walls_.for_each_contact(
                    p.position[i], p.radius[i], time_, [&](const geometry::WallContact& c) {
                        if (c.slot != w.slot) return;
                        const contact::ContactFrame f{c.normal, c.overlap, p.radius[i],
                                                      mass_of(p, i), Vec3::Zero()};
                        stored += law.normal_energy(table(p.material[i], c.material), f);
                    });
            }
        },
        law_);
    EnergyState e;
    e.kinetic = integrate::kinetic_energy(store_);
    e.potential = integrate::potential_energy(store_, cfg_.gravity);
    e.stored = stored;
    Real diss = 0;
    for (int k = 0; k < n_contact_kinds; ++k)
        diss += ledger_.impact[static_cast<std::size_t>(k)] +
                ledger_.abrasion[static_cast<std::size_t>(k)];
    e.dissipated = diss + ledger_.spring_work;
    e.drive_work = ledger_.drive_work;
    std::vector<Real> v{e.kinetic, e.potential, e.stored, e.dissipated, e.drive_work};
    decomp_.comm().sum_in_place(v);
    return {v[0], v[1], v[2], v[3], v[4]};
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
    rebuild_with(std::move(history), !exact, !exact);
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
