#include "millwear/parallel/slab_decomposition.hpp"

// GCC 12 reports a false -Wrestrict inside std::string concatenation in InputError::compose
// (GCC bug 105329); it is not in this module's code.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#include "millwear/core/error.hpp"
#pragma GCC diagnostic pop
#include "millwear/parallel/field_bytes.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace mw::parallel {

namespace {

constexpr const char* api = "parallel::SlabDecomposition";

static_assert(std::is_trivially_copyable_v<HistoryEntry>, "history travels as bytes");

/// Bytes of all fields of one particle.
std::size_t particle_bytes(ParticleStore& s) {
    std::size_t b = 0;
    for_each_field(s, [&b](const char*, auto& f, Sync) { b += detail::elem_bytes_of(f); });
    return b;
}

/// Reorders the particles [begin, begin + perm.size()) so that new[begin + k] = old[begin +
/// perm[k]], every field. perm must be a permutation of 0..perm.size()-1.
void permute_range(ParticleStore& s, std::size_t begin, const std::vector<std::size_t>& perm) {
    std::vector<std::byte> tmp;
    for_each_field(s, [&](const char*, auto& f, Sync) {
        const detail::FieldBytes b = detail::field_bytes(f);
        std::byte* base = b.data + begin * b.elem_bytes;
        tmp.resize(perm.size() * b.elem_bytes);
        for (std::size_t k = 0; k < perm.size(); ++k)
            std::memcpy(tmp.data() + k * b.elem_bytes, base + perm[k] * b.elem_bytes, b.elem_bytes);
        if (!tmp.empty()) std::memcpy(base, tmp.data(), tmp.size());
    });
}

/// Exchanges variable byte blocks with every rank: send[r] goes to rank r; returns what came from
/// each rank, concatenated in rank order, with per-rank byte counts in recv_bytes.
std::vector<std::byte> exchange_blocks(const Comm& comm,
                                       const std::vector<std::vector<std::byte>>& send,
                                       std::vector<std::int64_t>& recv_bytes) {
    const auto p = static_cast<std::size_t>(comm.size());
    std::vector<std::int64_t> send_bytes(p);
    for (std::size_t r = 0; r < p; ++r) send_bytes[r] = static_cast<std::int64_t>(send[r].size());
    recv_bytes.assign(p, 0);
    MPI_Alltoall(send_bytes.data(), 1, MPI_INT64_T, recv_bytes.data(), 1, MPI_INT64_T, comm.get());
    std::vector<std::byte> out(static_cast<std::size_t>(
        std::accumulate(recv_bytes.begin(), recv_bytes.end(), std::int64_t{0})));
    std::vector<MPI_Request> req;
    req.reserve(2 * p);
    std::size_t off = 0;
    constexpr int tag = 201;
    for (std::size_t r = 0; r < p; ++r) {
        if (recv_bytes[r] > 0) {
            req.emplace_back();
            MPI_Irecv(out.data() + off, static_cast<int>(recv_bytes[r]), MPI_BYTE,
                      static_cast<int>(r), tag, comm.get(), &req.back());
        }
        off += static_cast<std::size_t>(recv_bytes[r]);
    }
    for (std::size_t r = 0; r < p; ++r) {
        if (send[r].empty()) continue;
        req.emplace_back();
        MPI_Isend(send[r].data(), static_cast<int>(send[r].size()), MPI_BYTE, static_cast<int>(r),
                  tag, comm.get(), &req.back());
    }
    MPI_Waitall(static_cast<int>(req.size()), req.data(), MPI_STATUSES_IGNORE);
    return out;
}

template <class T> void append_pod(std::vector<std::byte>& buf, const T& v) {
    const std::size_t o = buf.size();
    buf.resize(o + sizeof(T));
    std::memcpy(buf.data() + o, &v, sizeof(T));
}

template <class T> T read_pod(const std::byte*& p) {
    T v;
    std::memcpy(&v, p, sizeof(T));
    p += sizeof(T);
    return v;
}

} // namespace

SlabDecomposition::SlabDecomposition(MPI_Comm comm, Real z_min, Real z_max)
    : comm_(std::make_shared<const Comm>(comm)) {
    if (!std::isfinite(z_min) || !std::isfinite(z_max) || !(z_min < z_max))
        throw InputError(api, "z_min, z_max",
                         fmt::format("need finite z_min < z_max, got [{}, {}]", z_min, z_max));
    bounds_ = equal_bounds(z_min, z_max, comm_->size());
}

std::vector<Real> SlabDecomposition::equal_bounds(Real z_min, Real z_max, int p) {
    if (p < 1) throw std::invalid_argument("SlabDecomposition::equal_bounds: p < 1");
    std::vector<Real> b(static_cast<std::size_t>(p) + 1);
    for (int r = 0; r <= p; ++r) b[static_cast<std::size_t>(r)] = z_min + (z_max - z_min) * r / p;
    b.back() = z_max;
    return b;
}

int SlabDecomposition::owner_in(const std::vector<Real>& bounds, Real z) noexcept {
    // interior boundaries b_1 .. b_{p-1}: the number of them <= z is the owner.
    const auto first = bounds.begin() + 1, last = bounds.end() - 1;
    if (std::isnan(z)) return static_cast<int>(bounds.size()) - 2;
    return static_cast<int>(std::upper_bound(first, last, z) - first);
}

MigrationStats SlabDecomposition::migrate(ParticleStore& s, HistoryList& history,
                                          bool sort_history) {
    if (s.size() != s.n_owned)
        throw std::logic_error("SlabDecomposition::migrate: drop the ghosts first");
    const std::size_t n = s.n_owned;
    const int me = rank();
    const auto p = static_cast<std::size_t>(size());

    // Whether each owned particle stays (1 B a ball, the leaving ones listed by destination).
    std::vector<std::uint8_t> stays(n);
    std::vector<std::vector<std::size_t>> leaving(p);
    std::vector<std::pair<GlobalId, int>> leaving_ids; // (id, dest), sorted by id below
    // A lost ball fails the run on every rank together (no rank left waiting in a collective).
    std::int64_t lost = 0;
    GlobalId first_lost = -1;
    for (std::size_t i = 0; i < n; ++i)
        if (!s.position[i].allFinite()) {
            if (lost++ == 0) first_lost = s.id[i];
        }
    if (comm_->sum(lost) > 0)
        throw RunFailure(
            lost > 0 ? fmt::format("{} particle(s) with a non-finite position, the first id {}",
                                   lost, first_lost)
                     : std::string("particles with a non-finite position on another rank"));
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3 x = s.position[i];
        const int dest = owner_of(x.z());
        stays[i] = dest == me ? 1 : 0;
        if (dest != me) {
            leaving[static_cast<std::size_t>(dest)].push_back(i);
            leaving_ids.emplace_back(s.id[i], dest);
        }
    }
    std::sort(leaving_ids.begin(), leaving_ids.end());

    // History entries leave with their owner; the others are compacted in place (no copy: the
    // history of a large charge is the largest array of a rebuild).
    std::vector<std::vector<HistoryEntry>> hist_out(p);
    if (!leaving_ids.empty()) {
        std::size_t w = 0;
        for (std::size_t q = 0; q < history.size(); ++q) {
            const HistoryEntry& h = history[q];
            const auto it = std::lower_bound(leaving_ids.begin(), leaving_ids.end(),
                                             std::pair<GlobalId, int>{h.owner, -1});
            if (it != leaving_ids.end() && it->first == h.owner)
                hist_out[static_cast<std::size_t>(it->second)].push_back(h);
            else if (w++ != q)
                history[w - 1] = h;
        }
        history.resize(w);
    }

    // Pack: [n_particles][n_history][field 0 of all][field 1 of all]...[history entries].
    std::vector<std::vector<std::byte>> send(p);
    const std::size_t pb = particle_bytes(s);
    for (std::size_t r = 0; r < p; ++r) {
        if (leaving[r].empty() && hist_out[r].empty()) continue;
        auto& buf = send[r];
        buf.reserve(16 + leaving[r].size() * pb + hist_out[r].size() * sizeof(HistoryEntry));
        append_pod(buf, static_cast<std::int64_t>(leaving[r].size()));
        append_pod(buf, static_cast<std::int64_t>(hist_out[r].size()));
        for_each_field(s, [&](const char*, auto& f, Sync) {
            const detail::FieldBytes b = detail::field_bytes(f);
            const std::size_t o = buf.size();
            buf.resize(o + leaving[r].size() * b.elem_bytes);
            for (std::size_t k = 0; k < leaving[r].size(); ++k)
                std::memcpy(buf.data() + o + k * b.elem_bytes,
                            b.data + leaving[r][k] * b.elem_bytes, b.elem_bytes);
        });
        for (const HistoryEntry& h : hist_out[r]) append_pod(buf, h);
    }
    std::vector<std::int64_t> recv_bytes;
    const std::vector<std::byte> recv = exchange_blocks(*comm_, send, recv_bytes);

    // Compact the particles that stay (stable).
    std::size_t kept = 0;
    for_each_field(s, [&](const char*, auto& f, Sync) {
        const detail::FieldBytes b = detail::field_bytes(f);
        std::size_t w = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (stays[i] == 0) continue;
            if (w != i)
                std::memmove(b.data + w * b.elem_bytes, b.data + i * b.elem_bytes, b.elem_bytes);
            ++w;
        }
        kept = w;
    });

    // Count arrivals, resize, unpack in rank order.
    std::size_t arrived = 0;
    {
        const std::byte* q = recv.data();
        for (std::size_t r = 0; r < p; ++r) {
            if (recv_bytes[r] == 0) continue;
            const std::byte* c = q;
            arrived += static_cast<std::size_t>(read_pod<std::int64_t>(c));
            q += recv_bytes[r];
        }
    }
    resize_with_room(s, kept + arrived);
    s.n_owned = kept + arrived;
    {
        const std::byte* q = recv.data();
        std::size_t at = kept;
        for (std::size_t r = 0; r < p; ++r) {
            if (recv_bytes[r] == 0) continue;
            const std::byte* c = q;
            const auto m = static_cast<std::size_t>(read_pod<std::int64_t>(c));
            const auto nh = static_cast<std::size_t>(read_pod<std::int64_t>(c));
            for_each_field(s, [&](const char*, auto& f, Sync) {
                const detail::FieldBytes b = detail::field_bytes(f);
                if (m > 0) std::memcpy(b.data + at * b.elem_bytes, c, m * b.elem_bytes);
                c += m * b.elem_bytes;
            });
            for (std::size_t k = 0; k < nh; ++k) history.push_back(read_pod<HistoryEntry>(c));
            at += m;
            q += recv_bytes[r];
            if (c != q) throw std::logic_error("SlabDecomposition::migrate: corrupt message");
        }
    }

    // Deterministic order: arrivals sorted by id; history sorted by (owner, partner).
    if (arrived > 1) {
        std::vector<std::size_t> perm(arrived);
        std::iota(perm.begin(), perm.end(), std::size_t{0});
        std::sort(perm.begin(), perm.end(),
                  [&](std::size_t a, std::size_t b) { return s.id[kept + a] < s.id[kept + b]; });
        permute_range(s, kept, perm);
    }
    if (sort_history)
        std::stable_sort(history.begin(), history.end(),
                         [](const HistoryEntry& a, const HistoryEntry& b) {
                             return a.owner != b.owner ? a.owner < b.owner : a.partner < b.partner;
                         });
    return {n - kept, arrived};
}

HaloPlan SlabDecomposition::build_halo(ParticleStore& s, Real cutoff) {
    if (!std::isfinite(cutoff) || cutoff < 0)
        throw InputError(api, "cutoff", fmt::format("must be finite and >= 0, got {}", cutoff));
    resize(s, s.n_owned); // drop old ghosts
    const int me = rank();
    const int p = size();
    std::vector<std::vector<LocalIndex>> send_to(static_cast<std::size_t>(p));
    // Distance in z from z to slab r; the first and last slabs extend to -inf / +inf.
    const auto dist = [this, p](Real z, int r) {
        const Real lo = r == 0 ? -INFINITY : bounds_[static_cast<std::size_t>(r)];
        const Real hi = r == p - 1 ? INFINITY : bounds_[static_cast<std::size_t>(r) + 1];
        return z < lo ? lo - z : (z >= hi ? z - hi : Real(0));
    };
    for (std::size_t i = 0; i < s.n_owned; ++i) {
        const Real z = s.position[i].z();
        const int home = owner_of(z); // the particle may have left this slab since migrate
        // The slabs within cutoff form a contiguous range around `home`.
        for (int r = home; r >= 0; --r) {
            if (r != home && dist(z, r) > cutoff) break;
            if (r != me) send_to[static_cast<std::size_t>(r)].push_back(static_cast<LocalIndex>(i));
        }
        for (int r = home + 1; r < p; ++r) {
            if (dist(z, r) > cutoff) break;
            if (r != me) send_to[static_cast<std::size_t>(r)].push_back(static_cast<LocalIndex>(i));
        }
    }
    std::size_t fwd_bytes = 0;
    for_each_field(s, [&fwd_bytes](const char*, auto& f, Sync sync) {
        if (sync == Sync::every_step) fwd_bytes += detail::elem_bytes_of(f);
    });
    HaloPlan plan(comm_, send_to, s.n_owned, fwd_bytes);
    resize_with_room(s, s.n_owned + plan.n_ghost());
    plan.forward_all(s);
    return plan;
}

void SlabDecomposition::set_bounds(const std::vector<Real>& b, const std::string& source) {
    const auto p = static_cast<std::size_t>(size());
    if (b.size() != p + 1)
        throw InputError(source, "bounds",
                         fmt::format("needs ranks + 1 = {} values, got {} (restart with the rank "
                                     "count of the run that wrote it)",
                                     p + 1, b.size()));
    if (b.front() != bounds_.front() || b.back() != bounds_.back())
        throw InputError(source, "bounds",
                         fmt::format("must run from z_min = {} to z_max = {}, got [{}, {}]",
                                     bounds_.front(), bounds_.back(), b.front(), b.back()));
    for (std::size_t k = 0; k < p; ++k)
        if (!std::isfinite(b[k + 1]) || !(b[k] < b[k + 1]))
            throw InputError(
                source, fmt::format("bounds[{}]", k + 1),
                fmt::format("must be finite and > bounds[{}] = {}, got {}", k, b[k], b[k + 1]));
    std::vector<Real> lo(b), hi(b);
    comm_->min_in_place(lo);
    comm_->max_in_place(hi);
    if (lo != hi) throw InputError(source, "bounds", "must be the same on every rank");
    bounds_ = b;
}

std::vector<Real> SlabDecomposition::cost_per_slab(std::span<const Real> z,
                                                   std::span<const Real> cost) const {
    std::vector<Real> c(static_cast<std::size_t>(size()), 0.0);
    for (std::size_t i = 0; i < z.size(); ++i)
        c[static_cast<std::size_t>(owner_of(z[i]))] += cost[i];
    comm_->sum_in_place(c);
    return c;
}

bool SlabDecomposition::rebalance(std::span<const Real> z, std::span<const Real> cost,
                                  Real min_thickness, Real tolerance, Scratch* scratch) {
    const int p = size();
    const Real z_min = bounds_.front(), z_max = bounds_.back();
    if (z.size() != cost.size())
        throw InputError(
            api, "cost_of_owned",
            fmt::format("needs one cost per owned particle ({}), got {}", z.size(), cost.size()));
    if (!(min_thickness > 0) || !(min_thickness * p <= z_max - z_min))
        throw InputError(
            api, "min_thickness",
            fmt::format("must be in (0, (z_max - z_min) / ranks] = (0, {}], got {} "
                        "(with this thickness use at most {} ranks)",
                        (z_max - z_min) / p, min_thickness,
                        min_thickness > 0 ? std::floor((z_max - z_min) / min_thickness) : Real(p)));
    if (!(tolerance >= 0 && tolerance < 1))
        throw InputError(api, "tolerance", fmt::format("must be in [0, 1), got {}", tolerance));
    // Checked collectively, so that every rank throws together.
    std::int64_t bad = -1;
    for (std::size_t i = 0; i < cost.size() && bad < 0; ++i)
        if (!std::isfinite(cost[i]) || cost[i] < 0) bad = static_cast<std::int64_t>(i);
    if (comm_->max(bad) >= 0)
        throw InputError(
            api, bad >= 0 ? fmt::format("cost_of_owned[{}]", bad) : std::string("cost_of_owned"),
            bad >= 0 ? fmt::format("must be finite and >= 0, got {}",
                                   cost[static_cast<std::size_t>(bad)])
                     : std::string("must be finite and >= 0 (bad on another rank)"));
    if (p == 1) return false;

    const std::vector<Real> now = cost_per_slab(z, cost);
    const Real total = std::accumulate(now.begin(), now.end(), Real(0));
    if (!(total > 0)) return false;
    const Real mean = total / p;
    Real worst = 0;
    for (Real c : now) worst = std::max(worst, std::abs(c / mean - 1));
    if (worst <= tolerance) return false;

    // Local particles sorted by z with prefix sums of cost: cost below c is one binary search.
    // (32-bit order: a rank holds fewer than 2^31 particles, the engine checks it)
    Scratch own;
    Scratch& sc = scratch != nullptr ? *scratch : own;
    const std::span<std::uint32_t> order = sc.take<std::uint32_t>(z.size());
    std::iota(order.begin(), order.end(), std::uint32_t{0});
    std::sort(order.begin(), order.end(),
              [&](std::uint32_t a, std::uint32_t b) { return z[a] < z[b]; });
    const std::span<Real> zs = sc.take<Real>(z.size()), prefix = sc.take<Real>(z.size() + 1);
    prefix[0] = 0;
    for (std::size_t k = 0; k < order.size(); ++k) {
        zs[k] = z[order[k]];
        prefix[k + 1] = prefix[k] + cost[order[k]];
    }
    const auto below = [&](Real c) {
        return prefix[static_cast<std::size_t>(std::lower_bound(zs.begin(), zs.end(), c) -
                                               zs.begin())];
    };

    // Simultaneous bisection of the p-1 interior bounds on the global cost below them:
    // b_k solves C(z < b_k) = k * total / p. One allreduce of p-1 numbers per halving.
    const auto nb = static_cast<std::size_t>(p - 1);
    std::vector<Real> lo(nb, z_min), hi(nb, z_max), mid(nb), acc(nb);
    for (int it = 0; it < 64; ++it) {
        for (std::size_t k = 0; k < nb; ++k) {
            mid[k] = 0.5 * (lo[k] + hi[k]);
            acc[k] = below(mid[k]);
        }
        comm_->sum_in_place(acc);
        bool moved = false;
        for (std::size_t k = 0; k < nb; ++k) {
            const Real target = total * static_cast<Real>(k + 1) / p;
            if (mid[k] == lo[k] || mid[k] == hi[k]) continue;
            moved = true;
            if (acc[k] < target)
                lo[k] = mid[k];
            else
                hi[k] = mid[k];
        }
        if (!moved) break;
    }
    // hi[k] is the smallest position found with C(z < hi) >= target; the particles that sit
    // between lo and hi (a tie at one z) go to the upper slab.
    std::vector<Real> nbnd;
    nbnd.reserve(nb + 2);
    nbnd.push_back(z_min);
    nbnd.insert(nbnd.end(), hi.begin(), hi.end());
    nbnd.push_back(z_max);
    // Project onto the feasible set {b_{k+1} - b_k >= t}: a forward then a backward sweep.
    for (std::size_t k = 1; k < nbnd.size() - 1; ++k)
        nbnd[k] = std::max(nbnd[k], nbnd[k - 1] + min_thickness);
    for (std::size_t k = nbnd.size() - 2; k >= 1; --k)
        nbnd[k] = std::min(nbnd[k], nbnd[k + 1] - min_thickness);
    // Every rank computed the same numbers from the same reduced sums; make that bitwise certain.
    MPI_Bcast(nbnd.data(), static_cast<int>(nbnd.size()), MPI_DOUBLE, 0, comm_->get());
    if (nbnd == bounds_) return false;
    bounds_ = std::move(nbnd);
    return true;
}

} // namespace mw::parallel
