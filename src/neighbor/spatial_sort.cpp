#include "millwear/neighbor/spatial_sort.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numeric>
#include <span>
#include <stdexcept>
#include <tuple>
#include <type_traits>
#include <utility>

namespace mw::neighbor {

namespace {

template <class I>
void sort_into(const ParticleStore& s, Real cell_size, std::span<I> perm, Scratch& scratch) {
    if (!(cell_size > 0) || !std::isfinite(cell_size))
        throw std::invalid_argument(
            fmt::format("spatial_sort: cell size must be > 0, got {}", cell_size));
    const std::size_t n = s.n_owned;
    if (perm.size() != n)
        throw std::invalid_argument(
            fmt::format("spatial_sort: the permutation has room for {} entries, the store owns {}",
                        perm.size(), n));
    std::iota(perm.begin(), perm.end(), I{0});
    if (n == 0) return;
    Real lo[3], hi[3];
    for (int c = 0; c < 3; ++c) lo[c] = hi[c] = s.position[0][c];
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            lo[c] = std::min(lo[c], s.position[i][c]);
            hi[c] = std::max(hi[c], s.position[i][c]);
        }
    const auto cell = [&](Real v, int c) {
        const Real f = std::floor((v - lo[c]) / cell_size);
        return std::isfinite(f) ? static_cast<std::int64_t>(std::clamp(f, Real(0), Real(4e18)))
                                : std::int64_t{0};
    };
    // Sort by the key of each particle (z, y, x cell, then id).
    const auto sort_by = [&](auto key_of) {
        using K = decltype(key_of(std::size_t{0}));
        std::vector<K> own;
        std::span<K> key;
        if constexpr (std::is_trivially_copyable_v<K>) {
            key = scratch.take<K>(n);
        } else {
            own.resize(n);
            key = own;
        }
        for (std::size_t i = 0; i < n; ++i) key[i] = key_of(i);
        std::sort(perm.begin(), perm.end(), [key](I a, I b) { return key[a] < key[b]; });
    };
    // One 64-bit key when the three cells and the id fit in 64 bits (each axis and the id in
    // the bits its largest value needs: a charge of 1e5-1e6 balls needs 30-40): 16 bytes a
    // particle with the permutation itself, the largest temporary of a sort. Else the cells
    // packed into one code when they fit in 21 bits per axis (the cell of the largest coordinate
    // is the largest) beside the id (24 bytes), else three numbers and the id. The same order.
    const std::uint64_t c_max[3] = {static_cast<std::uint64_t>(cell(hi[0], 0)),
                                    static_cast<std::uint64_t>(cell(hi[1], 1)),
                                    static_cast<std::uint64_t>(cell(hi[2], 2))};
    StoreId id_min = s.id[0], id_max = s.id[0];
    for (std::size_t i = 0; i < n; ++i) {
        id_min = std::min(id_min, s.id[i]);
        id_max = std::max(id_max, s.id[i]);
    }
    const int bx = std::bit_width(c_max[0]), by = std::bit_width(c_max[1]),
              bz = std::bit_width(c_max[2]);
    const int bid = id_min >= 0 ? std::bit_width(static_cast<std::uint64_t>(id_max)) : 64;
    constexpr std::int64_t kBits = 21, kLimit = std::int64_t{1} << kBits;
    if (bx + by + bz + bid <= 64) {
        sort_by([&](std::size_t i) {
            const auto x = s.position[i];
            const auto cz = static_cast<std::uint64_t>(cell(x.z(), 2)),
                       cy = static_cast<std::uint64_t>(cell(x.y(), 1)),
                       cx = static_cast<std::uint64_t>(cell(x.x(), 0));
            return (((((cz << by) | cy) << bx) | cx) << bid) | static_cast<std::uint64_t>(s.id[i]);
        });
    } else if (cell(hi[0], 0) < kLimit && cell(hi[1], 1) < kLimit && cell(hi[2], 2) < kLimit) {
        sort_by([&](std::size_t i) {
            const auto x = s.position[i];
            return std::pair{(static_cast<std::uint64_t>(cell(x.z(), 2)) << (2 * kBits)) |
                                 (static_cast<std::uint64_t>(cell(x.y(), 1)) << kBits) |
                                 static_cast<std::uint64_t>(cell(x.x(), 0)),
                             s.id[i]};
        });
    } else {
        sort_by([&](std::size_t i) {
            const auto x = s.position[i];
            return std::tuple{cell(x.z(), 2), cell(x.y(), 1), cell(x.x(), 0), s.id[i]};
        });
    }
}

template <class I>
void permute(ParticleStore& s, std::span<const I> perm, Scratch& scratch, bool skip_forces) {
    const std::size_t n = s.n_owned;
    if (perm.size() != n)
        throw std::invalid_argument(fmt::format(
            "apply_permutation: permutation has {} entries, the store owns {}", perm.size(), n));
    const std::span<char> seen = scratch.take<char>(n);
    std::fill(seen.begin(), seen.end(), 0);
    for (const I k : perm) {
        if (static_cast<std::size_t>(k) >= n || seen[static_cast<std::size_t>(k)])
            throw std::invalid_argument("apply_permutation: not a permutation of 0..n_owned-1");
        seen[static_cast<std::size_t>(k)] = 1;
    }
    // In place, cycle by cycle (new[k] = old[perm[k]]): no copy of a field beside the store
    // (a Field3 is 24 bytes a particle; docs/performance.md §5).
    for_each_field(s, [&](const char*, auto& f, Sync) {
        using F = std::remove_reference_t<decltype(f)>;
        if constexpr (std::is_same_v<F, Field3>)
            if (skip_forces && (&f == &s.force || &f == &s.torque)) return;
        std::size_t eb = 0;
        std::byte* data = nullptr;
        if constexpr (std::is_same_v<F, Field3>) {
            eb = 3 * sizeof(Real);
            data = reinterpret_cast<std::byte*>(f.raw().data());
        } else {
            static_assert(std::is_trivially_copyable_v<typename F::value_type>);
            eb = sizeof(typename F::value_type);
            data = reinterpret_cast<std::byte*>(f.data());
        }
        std::byte held[3 * sizeof(Real)];
        std::fill(seen.begin(), seen.end(), 0);
        for (std::size_t start = 0; start < n; ++start) {
            if (seen[start]) continue;
            std::memcpy(held, data + start * eb, eb);
            for (std::size_t j = start;;) {
                seen[j] = 1;
                const auto k = static_cast<std::size_t>(perm[j]);
                if (k == start) {
                    std::memcpy(data + j * eb, held, eb);
                    break;
                }
                std::memcpy(data + j * eb, data + k * eb, eb);
                j = k;
            }
        }
    });
}

} // namespace

std::vector<std::size_t> spatial_sort(const ParticleStore& s, Real cell_size) {
    std::vector<std::size_t> perm(s.n_owned);
    Scratch none;
    sort_into(s, cell_size, std::span<std::size_t>(perm), none);
    return perm;
}

void spatial_sort(const ParticleStore& s, Real cell_size, std::span<std::uint32_t> perm,
                  Scratch& scratch) {
    if (s.n_owned > std::numeric_limits<std::uint32_t>::max())
        throw std::invalid_argument("spatial_sort: more than 2^32 - 1 particles for 32 bits");
    sort_into(s, cell_size, perm, scratch);
}

void apply_permutation(ParticleStore& s, const std::vector<std::size_t>& perm) {
    Scratch none;
    permute(s, std::span<const std::size_t>(perm), none, false);
}

void apply_permutation(ParticleStore& s, std::span<const std::uint32_t> perm, Scratch& scratch,
                       bool skip_forces) {
    permute(s, perm, scratch, skip_forces);
}

} // namespace mw::neighbor
