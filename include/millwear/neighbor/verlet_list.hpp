#pragma once
/// \file
/// Half Verlet pair lists with a skin, under the pair rule of docs/parallel.md.
#include "millwear/core/pod_array.hpp"
#include "millwear/core/types.hpp"
#include "millwear/neighbor/cell_list.hpp"
#include "millwear/particles/store.hpp"

#include <cstddef>
#include <utility>
#include <vector>

namespace mw::neighbor {

/// Half pair list for owned + ghost particles. Pair k is (a[k], b[k]) with id[a] < id[b] and a
/// owned: listed exactly once on the rank that owns the smaller id, b owned or ghost,
/// |x_a - x_b| < r_a + r_b + skin. Ghost-ghost pairs never appear. The order is cell-major (z-major
/// cells, then index within a cell): deterministic for a given store order.
struct PairList {
    PodArray<LocalIndex> a, b; ///< the largest arrays of a run: grown without a copy

    std::size_t size() const noexcept { return a.size(); }
    void clear() noexcept {
        a.clear();
        b.clear();
    }
};

class VerletList {
public:
    /// Builds `out` (cleared first) with a cell list of edge 2 r_max + skin over owned + ghosts
    /// (half stencil: each pair's distance is computed once) and records the reference positions of
    /// the owned particles (unless `record_reference` is false: the caller then hands them over
    /// with set_reference()). skin >= 0 [m], else std::invalid_argument.
    /// With a `scratch`, the build's temporaries (the cell list's bins and the packed copy) are
    /// placed in it and the bins are released at the end (cells() then has none).
    void build(const ParticleStore& s, Real skin, PairList& out, bool record_reference = true,
               Scratch* scratch = nullptr);
    /// Takes `ref` (interleaved positions of the owned particles, 3 per particle) as the
    /// reference positions of the list last built: a restore that built the list from saved
    /// positions passes them in without a copy.
    void set_reference(std::vector<Real>&& ref) noexcept {
        ref_ = std::move(ref);
        n_ref_ = ref_.size() / 3;
    }
    /// True if any owned particle moved more than skin/2 [m] from its reference position (strictly
    /// greater), or if the owned count changed since build. Local: the caller reduces over ranks.
    bool exceeded_half_skin(const ParticleStore& s) const;

    Real skin() const noexcept { return skin_; }
    /// (skin/2)^2 [m^2]: the squared displacement exceeded_half_skin() compares against.
    Real half_skin_limit2() const noexcept { return 0.25 * skin_ * skin_; }
    /// Positions of the owned particles when the list was built (interleaved), for checkpoints.
    const std::vector<Real>& reference_positions() const noexcept { return ref_; }
    /// The cell list of the last build (its bins freed by release_cells()).
    const CellList& cells() const noexcept { return cells_; }
    /// Frees the cell list's bins, which only a build reads: 4 B a particle and 4 B a cell that
    /// are otherwise resident between rebuilds, under the next rebuild's peak (a build with a
    /// scratch, as the engine's, releases them itself; docs/performance.md §5).
    void release_cells() noexcept { cells_.release(); }
    /// Heap bytes of the reference positions and the cell list (capacities; the packed copy
    /// lives during a build only).
    std::size_t memory_bytes() const noexcept {
        return ref_.capacity() * sizeof(Real) + cells_.memory_bytes();
    }

private:
    Real skin_ = 0;
    std::size_t n_ref_ = 0;
    std::vector<Real> ref_; ///< interleaved reference positions of the owned particles
    CellList cells_;
    /// One particle in cell order: position, radius, store index (40 bytes; the id and the
    /// owned flag are looked up in the store for the few tests that hit).
    struct Packed {
        Real x, y, z, r;
        LocalIndex index;
    };
};

} // namespace mw::neighbor
