#pragma once
/// \file
/// Slab decomposition of the mill along its axis z: rank r owns the particles with
/// bounds()[r] <= z < bounds()[r+1]; particles below z_min belong to rank 0, those at or above
/// z_max to the last rank (a mill has end walls, nothing is periodic). See docs/parallel.md.
#include "millwear/core/scratch.hpp"
#include "millwear/core/types.hpp"
#include "millwear/parallel/comm.hpp"
#include "millwear/parallel/halo_plan.hpp"
#include "millwear/particles/store.hpp"

#include <mpi.h>

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace mw::parallel {

/// What one migrate() call moved on this rank.
struct MigrationStats {
    std::size_t left = 0;    ///< owned particles sent to other ranks
    std::size_t arrived = 0; ///< particles received from other ranks
};

class SlabDecomposition {
public:
    /// Equal-thickness slabs over [z_min, z_max] [m]. Collective (duplicates `comm`).
    /// Throws InputError unless z_min < z_max, both finite.
    SlabDecomposition(MPI_Comm comm, Real z_min, Real z_max);

    Real lo() const noexcept { return bounds_[static_cast<std::size_t>(comm_->rank())]; }
    Real hi() const noexcept { return bounds_[static_cast<std::size_t>(comm_->rank()) + 1]; }
    /// size()+1 slab boundaries, bounds().front() = z_min, bounds().back() = z_max [m].
    const std::vector<Real>& bounds() const noexcept { return bounds_; }
    const Comm& comm() const noexcept { return *comm_; }
    int rank() const noexcept { return comm_->rank(); }
    int size() const noexcept { return comm_->size(); }

    /// The rank owning axial position z [m]; z outside [z_min, z_max] (and NaN) goes to the
    /// first/last rank.
    int owner_of(Real z) const noexcept { return owner_in(bounds_, z); }

    /// The boundaries of `p` equal slabs over [z_min, z_max]: those a decomposition starts
    /// with. Without a communicator: a scene keeps the balls of one rank's first slab with it
    /// (sim::ScenePart), before the engine exists.
    static std::vector<Real> equal_bounds(Real z_min, Real z_max, int p);
    /// owner_of() for slab boundaries `bounds` (size()+1 of them).
    static int owner_in(const std::vector<Real>& bounds, Real z) noexcept;

    /// Precondition: no ghosts (store.size() == store.n_owned). Sends every owned particle whose z
    /// is outside this slab to its owner with all its fields (for_each_field) and the history
    /// entries whose owner is that particle; appends what arrives. Order afterwards: particles that
    /// stayed keep their relative order, arrivals follow sorted by id; `history` is sorted by
    /// (owner, partner), or with `sort_history = false` (a caller that looks entries up by id,
    /// as the engine) holds the entries that stayed in their order, then the arrivals in rank
    /// order. A history entry whose owner is not an owned particle here stays here.
    /// Collective. Throws RunFailure for a non-finite position.
    MigrationStats migrate(ParticleStore& store, HistoryList& history, bool sort_history = true);

    /// Drops existing ghosts, then appends as ghosts copies of every owned particle within
    /// `cutoff` [m] (distance in z to the slab, <= cutoff) of another rank's slab (every such rank,
    /// not only the adjacent ones), with all on_ghost_create and every_step fields; reverse_sum
    /// fields of the new ghosts are zero. For the pair rule use cutoff >= 2 r_max + skin.
    /// Collective. Throws InputError for a negative or non-finite cutoff.
    HaloPlan build_halo(ParticleStore& store, Real cutoff);

    /// Moves the slab boundaries so every slab carries about the same total cost (cost per owned
    /// particle, e.g. 1 or its contact count), keeping each slab at least min_thickness [m] thick.
    /// Does nothing (returns false) when the current max |cost_r / mean - 1| <= tolerance.
    /// Returns true if the bounds changed. Collective; the caller migrates afterwards.
    /// Throws InputError unless 0 < min_thickness <= (z_max - z_min) / size(), 0 <= tolerance < 1,
    /// costs are finite and >= 0, and the spans have equal length. Its temporaries (20 B an
    /// owned particle) are placed in `scratch` when one is given.
    bool rebalance(std::span<const Real> z_of_owned, std::span<const Real> cost_of_owned,
                   Real min_thickness, Real tolerance = rebalance_tolerance,
                   Scratch* scratch = nullptr);
    /// The default tolerance of rebalance().
    static constexpr Real rebalance_tolerance = 0.05;

    /// Restores bounds saved with bounds() (checkpoint restart with the same rank count, so that a
    /// resumed run decomposes exactly as the uninterrupted one). Collective: every rank must pass
    /// the same values. Throws InputError (file `source`, key "bounds") unless there are size()+1
    /// finite, strictly increasing values from z_min to z_max, identical on all ranks.
    void set_bounds(const std::vector<Real>& bounds, const std::string& source = "checkpoint");

    /// Total cost per slab under the current bounds (collective), size() entries.
    std::vector<Real> cost_per_slab(std::span<const Real> z_of_owned,
                                    std::span<const Real> cost_of_owned) const;

private:
    std::shared_ptr<const Comm> comm_;
    std::vector<Real> bounds_;
};

} // namespace mw::parallel
