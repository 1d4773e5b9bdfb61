#pragma once
/// \file
/// Uniform cell list (counting sort, flat arrays, reused between builds: no per-cell heap
/// allocation). Cells cover the bounding box of the particles it is built from.
#include "millwear/core/scratch.hpp"
#include "millwear/core/types.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace mw::neighbor {

class CellList {
public:
    CellList() = default;
    // Moved, the bins stay where they are (a vector's move keeps its block); not copyable:
    // its views of the bins would still see the original's.
    CellList(CellList&&) noexcept = default;
    CellList& operator=(CellList&&) noexcept = default;
    CellList(const CellList&) = delete;
    CellList& operator=(const CellList&) = delete;

    /// Bins particles [0, n) of `position` into cubic cells of edge >= `cell_size` [m]. If the
    /// bounding box would need more than max(8 n, 4096) cells (e.g. one ball far away), the edge
    /// grows until it does not. Throws RunFailure for a non-finite position, std::invalid_argument
    /// for cell_size <= 0. With a `scratch`, the bins are placed in it (valid while it lives:
    /// release() them before it goes); else they are the list's own, kept between builds.
    void build(const Field3& position, std::size_t n, Real cell_size, Scratch* scratch = nullptr);

    std::array<std::int64_t, 3> dims() const noexcept { return dims_; }
    Real cell_size() const noexcept { return h_; }
    std::size_t n_cells() const noexcept { return start_.empty() ? 0 : start_.size() - 1; }
    /// Cell of a position (clamped into the grid).
    std::array<std::int64_t, 3> cell_of(const Real* x) const noexcept;
    std::int64_t linear(std::int64_t ix, std::int64_t iy, std::int64_t iz) const noexcept {
        return (iz * dims_[1] + iy) * dims_[0] + ix;
    }
    /// Particles of cell c are entries()[begin(c) .. begin(c+1)), ascending index.
    std::size_t begin(std::int64_t c) const noexcept { return start_[static_cast<std::size_t>(c)]; }
    std::span<const LocalIndex> entries() const noexcept { return entries_; }
    /// Frees the bins (start_, entries_); the grid's size and dims stay. The next build() makes
    /// them again.
    void release() noexcept {
        start_ = {};
        entries_ = {};
        std::vector<std::uint32_t>().swap(start_own_);
        std::vector<LocalIndex>().swap(entries_own_);
    }
    /// Heap bytes held (capacities of the list's own bins).
    std::size_t memory_bytes() const noexcept {
        return start_own_.capacity() * sizeof(std::uint32_t) +
               entries_own_.capacity() * sizeof(LocalIndex);
    }

private:
    Real h_ = 0;
    Real origin_[3] = {0, 0, 0};
    std::array<std::int64_t, 3> dims_ = {0, 0, 0};
    std::span<std::uint32_t> start_; ///< entries of cell c: [start_[c], start_[c+1]) (< 2^31)
    std::span<LocalIndex> entries_;
    std::vector<std::uint32_t> start_own_; ///< the bins when no scratch holds them
    std::vector<LocalIndex> entries_own_;
};

} // namespace mw::neighbor
