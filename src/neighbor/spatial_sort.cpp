#include "millwear/neighbor/spatial_sort.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <stdexcept>
#include <tuple>
#include <type_traits>

namespace mw::neighbor {

std::vector<std::size_t> spatial_sort(const ParticleStore& s, Real cell_size) {
    if (!(cell_size > 0) || !std::isfinite(cell_size))
        throw std::invalid_argument(
            fmt::format("spatial_sort: cell size must be > 0, got {}", cell_size));
    const std::size_t n = s.n_owned;
    std::vector<std::size_t> perm(n);
    std::iota(perm.begin(), perm.end(), std::size_t{0});
    if (n == 0) return perm;
    Real lo[3];
    for (int c = 0; c < 3; ++c) lo[c] = s.position[0][c];
    for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], s.position[i][c]);
    struct Key {
        std::int64_t z, y, x;
        GlobalId id;
    };
    std::vector<Key> key(n);
    const auto cell = [&](Real v, int c) {
        const Real f = std::floor((v - lo[c]) / cell_size);
        return std::isfinite(f) ? static_cast<std::int64_t>(std::clamp(f, Real(0), Real(4e18)))
                                : std::int64_t{0};
    };
    for (std::size_t i = 0; i < n; ++i) {
        const auto x = s.position[i];
        key[i] = {cell(x.z(), 2), cell(x.y(), 1), cell(x.x(), 0), s.id[i]};
    }
    std::sort(perm.begin(), perm.end(), [&key](std::size_t a, std::size_t b) {
        const Key &p = key[a], &q = key[b];
        return std::tie(p.z, p.y, p.x, p.id) < std::tie(q.z, q.y, q.x, q.id);
    });
    return perm;
}

void apply_permutation(ParticleStore& s, const std::vector<std::size_t>& perm) {
    const std::size_t n = s.n_owned;
    if (perm.size() != n)
        throw std::invalid_argument(fmt::format(
            "apply_permutation: permutation has {} entries, the store owns {}", perm.size(), n));
    std::vector<char> seen(n, 0);
    for (std::size_t k : perm) {
        if (k >= n || seen[k])
            throw std::invalid_argument("apply_permutation: not a permutation of 0..n_owned-1");
        seen[k] = 1;
    }
    std::vector<std::byte> tmp;
    for_each_field(s, [&](const char*, auto& f, Sync) {
        using F = std::remove_reference_t<decltype(f)>;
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
        tmp.resize(n * eb);
        for (std::size_t k = 0; k < n; ++k)
            std::memcpy(tmp.data() + k * eb, data + perm[k] * eb, eb);
        if (n > 0) std::memcpy(data, tmp.data(), n * eb);
    });
}

} // namespace mw::neighbor
