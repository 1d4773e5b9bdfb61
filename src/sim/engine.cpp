#include "millwear/sim/engine.hpp"

#include "millwear/core/error.hpp"
#include "millwear/integrate/verlet.hpp"
#include "millwear/neighbor/spatial_sort.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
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

/// Key of a ball-ball history entry: (smaller id, larger id).
struct PairKey {
    GlobalId lo, hi;
    auto operator<=>(const PairKey&) const = default;
};

} // namespace

Engine::Engine(MPI_Comm comm, EngineConfig cfg, Walls walls, const std::vector<ParticleInit>& init)
    : comm_(comm)
    , cfg_(std::move(cfg))
    , law_(contact::make_law(cfg_.law))
    , walls_(std::move(walls))
    , decomp_(comm, cfg_.z_min, cfg_.z_max) {
    if (!(cfg_.dt > 0)) throw InputError("<engine>", "scene.dt", "must be > 0");
    if (init.empty()) throw InputError("<engine>", "particles", "the scene has no particles");
    // Every rank reduces the same list: r_min/r_max are global without communication.
    const Real r_min = min_radius(init), r_max = max_radius(init);
    if (!(r_min > 0)) throw InputError("<engine>", "particles.radius", "must be > 0");
    if (cfg_.skin <= 0) cfg_.skin = 0.2 * r_min;
    cutoff_ = 2 * r_max + cfg_.skin;

    const std::size_t n_mat = cfg_.law.materials.size();
    for (std::size_t k = 0; k < init.size(); ++k) {
        const auto& p = init[k];
        if (p.material >= n_mat)
            throw InputError("<engine>", fmt::format("particles.{}.material", k),
                             "unknown material index");
        if (decomp_.owner_of(p.position.z()) != decomp_.rank()) continue;
        const Real rho = cfg_.law.materials[p.material].density;
        const Real mass = rho * 4.0 / 3.0 * pi * p.radius * p.radius * p.radius;
        push_particle(store_, static_cast<GlobalId>(k), p.material, p.radius, mass, p.position,
                      p.velocity, p.omega);
    }
    store_.n_owned = store_.size();
    ledger_.init(cfg_.book, walls_.n_facets(), walls_.n_lifters());
    rebuild();
    compute_forces(); // forces at t = 0 for the first half step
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
    b += (pairs_.a.capacity() + pairs_.b.capacity()) * sizeof(LocalIndex);
    b += pair_state_.capacity() * sizeof(ContactState);
    b += (wall_prev_.capacity() + wall_next_.capacity()) * sizeof(WallRecord);
    return b;
}

// ---------------------------------------------------------------------------------------------
// The time step (DESIGN.md §1), top to bottom.
// ---------------------------------------------------------------------------------------------
void Engine::step() {
    integrate::first_half(store_, cfg_.dt, cfg_.gravity); // v(n+1/2), x(n+1)
    time_ += cfg_.dt;
    ++step_;

    const int moved = verlet_.exceeded_half_skin(store_) ? 1 : 0;
    const int stop = (interrupt_ != nullptr && *interrupt_ != 0) ? 2 : 0;
    const int flags = decomp_.comm().max(moved | stop);
    if (flags & 2) interrupted_ = true;
    if (flags & 1) {
        rebuild(); // migrate, re-sort, new halo and lists; carries contact history
    } else {
        halo_->forward(store_); // ghost positions and velocities
    }
    compute_forces(); // F(n+1), dissipation and records

    integrate::second_half(store_, cfg_.dt, cfg_.gravity); // v(n+1)
    if (recording_) {
        ledger_.rec_time += cfg_.dt;
        ++ledger_.rec_steps;
    }
}

void Engine::compute_forces() {
    const std::size_t n = store_.size();
    std::fill_n(store_.force.raw().data(), 3 * n, 0.0);
    std::fill_n(store_.torque.raw().data(), 3 * n, 0.0);
    ledger_.torque_now = 0;
    std::visit(
        [&](const auto& lt) {
            pair_forces(lt.first, lt.second);
            walls_.visit([&](const auto& w) { wall_forces(lt.first, lt.second, w); });
        },
        law_);
    halo_->reverse(store_); // ghost force, torque and ball energies back to their owners
    ledger_.drive_work += walls_.omega() * ledger_.torque_now * cfg_.dt;
    if (recording_) {
        ledger_.rec_drive_work += walls_.omega() * ledger_.torque_now * cfg_.dt;
        ledger_.rec_torque_time += ledger_.torque_now * cfg_.dt;
    }
}

template <class Law, class Table> void Engine::pair_forces(const Law& law, const Table& table) {
    ParticleStore& p = store_;
    const Real dt = cfg_.dt;
    const bool rec = recording_;
    const bool book_balls = rec && cfg_.book.ball_energies;
    const bool spectra = rec && cfg_.book.spectra;
    Real d_imp = 0, d_abr = 0, d_spr = 0, max_ratio = max_overlap_ratio_;
    const std::size_t np = pairs_.size();
    for (std::size_t k = 0; k < np; ++k) {
        const auto a = static_cast<std::size_t>(pairs_.a[k]);
        const auto b = static_cast<std::size_t>(pairs_.b[k]);
        ContactState& st = pair_state_[k];
        const Vec3 d = p.position[b] - p.position[a];
        const Real rsum = p.radius[a] + p.radius[b];
        const Real dist2 = d.squaredNorm();
        if (dist2 >= rsum * rsum) {
            if (st.steps != 0) { // a collision event ended
                if (spectra) {
                    ledger_.spectrum_ball_ball.add(st.impact);
                    ++ledger_.events_ball_ball;
                }
                st = ContactState{};
            }
            continue;
        }
        const Real dist = std::sqrt(dist2);
        const Vec3 nrm = d / dist;
        const Real overlap = rsum - dist;
        const Vec3 lever_a = p.radius[a] * nrm, lever_b = -p.radius[b] * nrm;
        const Vec3 va = p.velocity[a] + p.omega[a].cross(lever_a);
        const Vec3 vb = p.velocity[b] + p.omega[b].cross(lever_b);
        const Real ma = p.mass[a], mb = p.mass[b];
        const contact::ContactFrame frame{nrm, overlap, p.radius[a] * p.radius[b] / rsum,
                                          ma * mb / (ma + mb), vb - va};
        const contact::ContactResult r =
            law.evaluate(table(p.material[a], p.material[b]), frame, st, dt);
        p.force[a] += r.force;
        p.force[b] -= r.force;
        p.torque[a] += lever_a.cross(r.force);
        p.torque[b] += lever_b.cross(Vec3(-r.force));
        d_imp += r.d_impact;
        d_abr += r.d_abrasion;
        d_spr += r.d_spring;
        if (book_balls) {
            p.e_impact[a] += 0.5 * r.d_impact;
            p.e_impact[b] += 0.5 * r.d_impact;
            p.e_abrasion[a] += 0.5 * r.d_abrasion;
            p.e_abrasion[b] += 0.5 * r.d_abrasion;
        }
        max_ratio = std::max(max_ratio, overlap / std::min(p.radius[a], p.radius[b]));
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

template <class Law, class Table, class WallSet>
void Engine::wall_forces(const Law& law, const Table& table, const WallSet& ws) {
    constexpr bool is_mill = std::is_same_v<WallSet, MillWalls>;
    ParticleStore& p = store_;
    const Real dt = cfg_.dt;
    const bool rec = recording_;
    const bool book_balls = rec && cfg_.book.ball_energies;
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
    Real torque = 0;
    Real max_ratio = max_overlap_ratio_;
    wall_next_.clear();
    std::size_t cursor = 0; // wall_prev_ is sorted by ball
    for (std::size_t i = 0; i < p.n_owned; ++i) {
        const auto li = static_cast<LocalIndex>(i);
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
            const contact::ContactFrame frame{c.normal, c.overlap, radius, p.mass[i],
                                              c.wall_velocity - vb};
            const contact::ContactResult r =
                law.evaluate(table(p.material[i], c.material), frame, st, dt);
            p.force[i] += r.force;
            p.torque[i] += lever.cross(r.force);
            const int kind = kind_index(c.kind);
            ledger_.impact[static_cast<std::size_t>(kind)] += r.d_impact;
            ledger_.abrasion[static_cast<std::size_t>(kind)] += r.d_abrasion;
            ledger_.spring_work += r.d_spring;
            if (rec) {
                ledger_.rec_impact[static_cast<std::size_t>(kind)] += r.d_impact;
                ledger_.rec_abrasion[static_cast<std::size_t>(kind)] += r.d_abrasion;
            }
            if (book_balls) {
                p.e_impact[i] += r.d_impact;
                p.e_abrasion[i] += r.d_abrasion;
            }
            if (book_facets && c.facet >= 0) {
                ledger_.facet_impact[static_cast<std::size_t>(c.facet)] += r.d_impact;
                ledger_.facet_abrasion[static_cast<std::size_t>(c.facet)] += r.d_abrasion;
            }
            if constexpr (is_mill) {
                if (c.kind != geometry::WallKind::static_mesh) {
                    // T = -sum (x_c x F_ball->wall) . z = sum (x_c x F_on_ball) . z
                    torque += c.point.x() * r.force.y() - c.point.y() * r.force.x();
                }
                if (lifter_forces && c.kind == geometry::WallKind::lifter) {
                    // the force of the balls on lifter k, summed in the lab frame (x, y); it is
                    // projected onto the lifter's frame once per step below
                    const auto k = static_cast<std::size_t>(ws.liner.facet(c.facet).lifter);
                    ledger_.lifter_fn_now[k] -= r.force.x();
                    ledger_.lifter_ft_now[k] -= r.force.y();
                    ++ledger_.lifter_contacts_now[k];
                }
            }
            max_ratio = std::max(max_ratio, c.overlap / radius);
            wall_next_.push_back({li, c.slot, st});
        };
        if constexpr (is_mill) {
            ws.liner.for_each_contact(x, radius, rotation, omega, on_contact);
        } else {
            ws.for_each_contact(x, radius, on_contact);
        }
        // keep this ball's records in slot order: the state does not depend on query order
        for (std::size_t q = next_begin + 1; q < wall_next_.size(); ++q)
            for (std::size_t u = q; u > next_begin && wall_next_[u - 1].slot > wall_next_[u].slot;
                 --u)
                std::swap(wall_next_[u - 1], wall_next_[u]);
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
    wall_prev_.swap(wall_next_);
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
    for (std::size_t k = 0; k < pairs_.size(); ++k) {
        if (pair_state_[k].steps == 0) continue;
        const GlobalId ia = store_.id[static_cast<std::size_t>(pairs_.a[k])];
        const GlobalId ib = store_.id[static_cast<std::size_t>(pairs_.b[k])];
        h.push_back({std::min(ia, ib), std::max(ia, ib), pair_state_[k]});
    }
    for (const auto& w : wall_prev_)
        h.push_back({store_.id[static_cast<std::size_t>(w.ball)], wall_partner(w.slot), w.state});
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
            const Real rr = std::hypot(x.x(), x.y());
            const Real rad = store_.radius[i];
            if (rr > r_limit + rad || x.z() < cfg_.z_min - rad || x.z() > cfg_.z_max + rad)
                ++local_escaped;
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

void Engine::rebuild() {
    check_health();
    rebuild_with(history());
}

void Engine::rebuild_with(std::vector<HistoryEntry> hist, bool reorganise) {
    resize(store_, store_.n_owned); // drop ghosts
    wall_prev_.clear();

    if (reorganise && cfg_.rebalance_every > 0 && decomp_.size() > 1 &&
        rebuilds_ % cfg_.rebalance_every == 0) {
        std::vector<Real> z(store_.n_owned), cost(store_.n_owned, 1.0);
        for (std::size_t i = 0; i < store_.n_owned; ++i) z[i] = store_.position[i].z();
        // Slabs thinner than the cutoff still work (ghosts then come from two slabs away), so
        // the floor only stops a slab from vanishing when the charge is short.
        const Real floor = std::min(cutoff_, 0.5 * (cfg_.z_max - cfg_.z_min) / decomp_.size());
        decomp_.rebalance(z, cost, floor);
    }
    decomp_.migrate(store_, hist);
    if (reorganise && cfg_.sort_every > 0 && rebuilds_ % cfg_.sort_every == 0)
        neighbor::apply_permutation(store_, neighbor::spatial_sort(store_, cutoff_));

    halo_.emplace(decomp_.build_halo(store_, cutoff_));
    verlet_.build(store_, cfg_.skin, pairs_);
    ++rebuilds_;

    // History back in: ball-ball entries by (lo, hi) id, wall entries by owner.
    std::vector<std::pair<PairKey, ContactState>> pair_hist;
    std::vector<std::pair<GlobalId, std::pair<int, ContactState>>> wall_hist;
    for (const auto& h : hist) {
        if (is_wall_partner(h.partner))
            wall_hist.push_back({h.owner, {wall_of_partner(h.partner), h.state}});
        else
            pair_hist.push_back({PairKey{h.owner, h.partner}, h.state});
    }
    std::sort(pair_hist.begin(), pair_hist.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    pair_state_.assign(pairs_.size(), ContactState{});
    if (!pair_hist.empty()) {
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            const GlobalId ia = store_.id[static_cast<std::size_t>(pairs_.a[k])];
            const GlobalId ib = store_.id[static_cast<std::size_t>(pairs_.b[k])];
            const PairKey key{std::min(ia, ib), std::max(ia, ib)};
            const auto it =
                std::lower_bound(pair_hist.begin(), pair_hist.end(), key,
                                 [](const auto& x, const PairKey& kk) { return x.first < kk; });
            if (it != pair_hist.end() && it->first == key) pair_state_[k] = it->second;
        }
    }
    if (!wall_hist.empty()) {
        std::vector<std::pair<GlobalId, std::size_t>> by_id(store_.n_owned);
        for (std::size_t i = 0; i < store_.n_owned; ++i) by_id[i] = {store_.id[i], i};
        std::sort(by_id.begin(), by_id.end());
        for (const auto& [owner, ws] : wall_hist) {
            const auto it = std::lower_bound(by_id.begin(), by_id.end(),
                                             std::pair<GlobalId, std::size_t>{owner, 0});
            if (it == by_id.end() || it->first != owner) continue; // not owned here: cannot be
            wall_prev_.push_back({static_cast<LocalIndex>(it->second), ws.first, ws.second});
        }
        std::sort(wall_prev_.begin(), wall_prev_.end(), [](const auto& x, const auto& y) {
            return x.ball != y.ball ? x.ball < y.ball : x.slot < y.slot;
        });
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
                if (pair_state_[k].steps == 0) continue;
                const auto a = static_cast<std::size_t>(pairs_.a[k]);
                const auto b = static_cast<std::size_t>(pairs_.b[k]);
                const Vec3 d = p.position[b] - p.position[a];
                const Real dist = d.norm();
                const Real rsum = p.radius[a] + p.radius[b];
                if (dist >= rsum) continue;
                const contact::ContactFrame f{
                    d / dist, rsum - dist, p.radius[a] * p.radius[b] / rsum,
                    p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]), Vec3::Zero()};
                stored += law.normal_energy(table(p.material[a], p.material[b]), f);
            }
            for (const auto& w : wall_prev_) {
                const auto i = static_cast<std::size_t>(w.ball);
                walls_.for_each_contact(
                    p.position[i], p.radius[i], time_, [&](const geometry::WallContact& c) {
                        if (c.slot != w.slot) return;
                        const contact::ContactFrame f{c.normal, c.overlap, p.radius[i], p.mass[i],
                                                      Vec3::Zero()};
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

void Engine::restore(const ParticleStore& owned, std::vector<HistoryEntry> history, Real time,
                     std::int64_t step, std::int64_t rebuilds, const std::vector<Real>* bounds,
                     const std::vector<Real>* rebuild_positions) {
    store_ = owned;
    store_.n_owned = store_.size();
    time_ = time;
    step_ = step;
    if (bounds) decomp_.set_bounds(*bounds);
    const bool exact =
        rebuild_positions != nullptr && rebuild_positions->size() == 3 * store_.n_owned;
    std::vector<Real> now;
    if (exact) { // build from the positions of the last rebuild, in the same order
        now = store_.position.storage();
        std::copy(rebuild_positions->begin(), rebuild_positions->end(),
                  store_.position.storage().begin());
    }
    rebuild_with(std::move(history), !exact);
    if (exact) std::copy(now.begin(), now.end(), store_.position.storage().begin());
    rebuilds_ = rebuilds;
}

} // namespace mw::sim
