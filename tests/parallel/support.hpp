#pragma once
/// \file
/// Helpers of the parallel tests: reproducible random particles (every field a function of the
/// id, so every rank can rebuild the reference) and gathering owned particles to rank 0.
// GCC 12 false -Wrestrict inside InputError::compose (GCC bug 105329)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#include "millwear/core/error.hpp"
#pragma GCC diagnostic pop
#include "millwear/parallel/comm.hpp"
#include "millwear/parallel/field_bytes.hpp"
#include "millwear/particles/store.hpp"

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <numeric>
#include <random>
#include <vector>

namespace mw::test {

/// Box the test particles live in; z may stick out of [z_lo, z_hi] by `spill`.
struct Box {
    Real x_hi = 0.2, y_hi = 0.2, z_lo = 0, z_hi = 1, spill = 0;
    Real r_lo = 0.005, r_hi = 0.02;
    Real v_max = 1; ///< |v| component bound [m/s]
};

/// Appends particle `id` with every field drawn from a generator seeded by (seed, id).
inline void push_random(ParticleStore& s, GlobalId id, const Box& b, unsigned seed) {
    std::mt19937_64 g(seed * 1000003ULL + static_cast<std::uint64_t>(id));
    std::uniform_real_distribution<Real> u(0, 1);
    const Real r = b.r_lo + (b.r_hi - b.r_lo) * u(g);
    const Vec3 x(b.x_hi * u(g), b.y_hi * u(g),
                 b.z_lo - b.spill + (b.z_hi - b.z_lo + 2 * b.spill) * u(g));
    const Vec3 v(b.v_max * (2 * u(g) - 1), b.v_max * (2 * u(g) - 1), b.v_max * (2 * u(g) - 1));
    const Vec3 w(2 * u(g) - 1, 2 * u(g) - 1, 2 * u(g) - 1);
    if (s.mass_per_r3.empty()) s.mass_per_r3.assign(3, mass_per_r3_of(7800));
    const std::size_t k = push_particle(s, id, static_cast<TypeId>(id % 3), r, x, v, w);
    s.force[k] = Vec3(u(g), u(g), u(g));
    s.torque[k] = Vec3(u(g), u(g), u(g));
    s.e_impact[k] = u(g);
    s.e_abrasion[k] = u(g);
}

/// The full reference set 0..n-1 (owned, no ghosts).
inline ParticleStore reference(std::size_t n, const Box& b, unsigned seed) {
    ParticleStore s;
    for (std::size_t i = 0; i < n; ++i) push_random(s, static_cast<GlobalId>(i), b, seed);
    s.n_owned = n;
    return s;
}

/// This rank's deliberately wrong initial share: ids with id % size == rank.
inline ParticleStore round_robin(std::size_t n, const Box& b, unsigned seed,
                                 const parallel::Comm& c) {
    ParticleStore s;
    for (std::size_t i = 0; i < n; ++i)
        if (static_cast<int>(i % static_cast<std::size_t>(c.size())) == c.rank())
            push_random(s, static_cast<GlobalId>(i), b, seed);
    s.n_owned = s.size();
    return s;
}

/// Gathers `count` elements of `elem` bytes from every rank to rank 0, rank order.
inline std::vector<std::byte> gather_bytes(const parallel::Comm& c, const std::byte* data,
                                           std::size_t count, std::size_t elem) {
    int mine = static_cast<int>(count * elem);
    std::vector<int> counts(static_cast<std::size_t>(c.size())), displs(counts.size());
    MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, c.get());
    std::exclusive_scan(counts.begin(), counts.end(), displs.begin(), 0);
    std::vector<std::byte> out(
        c.rank() == 0 ? static_cast<std::size_t>(std::accumulate(counts.begin(), counts.end(), 0))
                      : 0);
    MPI_Gatherv(data, mine, MPI_BYTE, out.data(), counts.data(), displs.data(), MPI_BYTE, 0,
                c.get());
    return out;
}

template <class V> auto gather(const parallel::Comm& c, const V& v) {
    using T = typename V::value_type;
    const auto b =
        gather_bytes(c, reinterpret_cast<const std::byte*>(v.data()), v.size(), sizeof(T));
    std::vector<T> out(b.size() / sizeof(T));
    if (!b.empty()) std::memcpy(static_cast<void*>(out.data()), b.data(), b.size());
    return out;
}

/// All owned particles of all ranks on rank 0, sorted by id (empty store elsewhere).
inline ParticleStore gather_owned(const parallel::Comm& c, ParticleStore& s) {
    std::vector<std::vector<std::byte>> blobs;
    for_each_field(s, [&](const char*, auto& f, Sync) {
        const auto fb = parallel::detail::field_bytes(f);
        blobs.push_back(gather_bytes(c, fb.data, s.n_owned, fb.elem_bytes));
    });
    const std::size_t total = blobs[0].size() / sizeof(decltype(s.id)::value_type);
    ParticleStore all;
    all.mass_per_r3 = s.mass_per_r3;
    resize(all, total);
    all.n_owned = total;
    std::size_t field = 0;
    for_each_field(all, [&](const char*, auto& f, Sync) {
        const auto fb = parallel::detail::field_bytes(f);
        if (!blobs[field].empty()) std::memcpy(fb.data, blobs[field].data(), blobs[field].size());
        ++field;
    });
    if (c.rank() != 0) return all;
    std::vector<std::size_t> perm(total);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    std::sort(perm.begin(), perm.end(),
              [&](std::size_t a, std::size_t b) { return all.id[a] < all.id[b]; });
    ParticleStore sorted;
    sorted.mass_per_r3 = s.mass_per_r3;
    resize(sorted, total);
    sorted.n_owned = total;
    std::size_t fi = 0;
    std::vector<parallel::detail::FieldBytes> src;
    for_each_field(
        all, [&](const char*, auto& f, Sync) { src.push_back(parallel::detail::field_bytes(f)); });
    for_each_field(sorted, [&](const char*, auto& f, Sync) {
        const auto d = parallel::detail::field_bytes(f);
        for (std::size_t k = 0; k < total; ++k)
            std::memcpy(d.data + k * d.elem_bytes, src[fi].data + perm[k] * d.elem_bytes,
                        d.elem_bytes);
        ++fi;
    });
    return sorted;
}

/// Bitwise equality of particle i of `a` and particle j of `b`, for the fields selected by `pick`.
template <class Pick>
bool same_fields(ParticleStore& a, std::size_t i, ParticleStore& b, std::size_t j, Pick pick) {
    std::vector<parallel::detail::FieldBytes> fa;
    std::vector<Sync> sy;
    for_each_field(a, [&](const char*, auto& f, Sync s) {
        fa.push_back(parallel::detail::field_bytes(f));
        sy.push_back(s);
    });
    bool ok = true;
    std::size_t k = 0;
    for_each_field(b, [&](const char*, auto& f, Sync) {
        const auto fb = parallel::detail::field_bytes(f);
        if (pick(sy[k]) && std::memcmp(fa[k].data + i * fa[k].elem_bytes,
                                       fb.data + j * fb.elem_bytes, fb.elem_bytes) != 0)
            ok = false;
        ++k;
    });
    return ok;
}

} // namespace mw::test
