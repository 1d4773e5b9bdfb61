#include "millwear/neighbor/cell_list.hpp"

#include "millwear/core/error.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace mw::neighbor {

void CellList::build(const Field3& position, std::size_t n, Real cell_size, Scratch* scratch) {
    if (!(cell_size > 0) || !std::isfinite(cell_size))
        throw std::invalid_argument(
            fmt::format("CellList: cell size must be > 0, got {}", cell_size));
    const Real* x = position.raw().data();
    Real lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
    if (n > 0) {
        for (int c = 0; c < 3; ++c) lo[c] = hi[c] = x[c];
        for (std::size_t i = 0; i < n; ++i)
            for (int c = 0; c < 3; ++c) {
                const Real v = x[3 * i + c];
                if (!std::isfinite(v))
                    throw RunFailure(
                        fmt::format("CellList: particle {} has a non-finite position", i));
                lo[c] = std::min(lo[c], v);
                hi[c] = std::max(hi[c], v);
            }
    }
    const auto max_cells = static_cast<Real>(std::max<std::size_t>(8 * n, 4096));
    h_ = cell_size;
    for (;;) {
        Real total = 1;
        for (int c = 0; c < 3; ++c) total *= std::floor((hi[c] - lo[c]) / h_) + 1;
        if (total <= max_cells) break;
        h_ *= 1.5;
    }
    for (int c = 0; c < 3; ++c) {
        origin_[c] = lo[c];
        dims_[static_cast<std::size_t>(c)] =
            static_cast<std::int64_t>(std::floor((hi[c] - lo[c]) / h_)) + 1;
    }
    const auto nc = static_cast<std::size_t>(dims_[0] * dims_[1] * dims_[2]);
    // Memory (docs/performance.md §5): the cell starts keep 1/8 headroom, so that the grid
    // growing by a layer as the charge moves does not reallocate them at every rebuild (each
    // reallocation would leave a hole in the heap), and a particle's cell is computed again in the
    // fill pass instead of being kept in an array of n cells (the same cells: same arithmetic).
    if (scratch != nullptr) {
        release();
        start_ = scratch->take<std::uint32_t>(nc + 1);
        entries_ = scratch->take<LocalIndex>(n);
    } else {
        if (start_own_.capacity() < nc + 1) {
            std::vector<std::uint32_t>().swap(start_own_);
            start_own_.reserve(nc + 1 + (nc + 1) / 8);
        }
        start_own_.resize(nc + 1);
        entries_own_.resize(n);
        start_ = start_own_;
        entries_ = entries_own_;
    }
    std::fill(start_.begin(), start_.end(), 0);
    const auto cell_index = [&](std::size_t i) {
        const auto c = cell_of(x + 3 * i);
        return static_cast<std::size_t>(linear(c[0], c[1], c[2]));
    };
    for (std::size_t i = 0; i < n; ++i) ++start_[cell_index(i) + 1];
    for (std::size_t c = 0; c < nc; ++c) start_[c + 1] += start_[c];
    // Fill with a running cursor per cell kept in start_ shifted by one, then shift back.
    for (std::size_t i = 0; i < n; ++i)
        entries_[start_[cell_index(i)]++] = static_cast<LocalIndex>(i);
    for (std::size_t c = nc; c > 0; --c) start_[c] = start_[c - 1];
    start_[0] = 0;
}

std::array<std::int64_t, 3> CellList::cell_of(const Real* x) const noexcept {
    std::array<std::int64_t, 3> c{};
    for (std::size_t k = 0; k < 3; ++k) {
        const Real f = std::floor((x[k] - origin_[k]) / h_);
        c[k] = std::clamp(static_cast<std::int64_t>(std::max(f, Real(0))), std::int64_t{0},
                          dims_[k] - 1);
    }
    return c;
}

} // namespace mw::neighbor
