#pragma once
/// \file
/// The per-particle datasets of a result file under the names of docs/output.md,
/// so that a driver cannot misspell them: /particles/final/* and /particles/trajectory/*.
/// All functions are collective (see h5file.hpp).
#include "millwear/output/h5file.hpp"
#include "millwear/particles/store.hpp"

#include <cstdint>
#include <span>

namespace mw::output {

/// The owned particles of one rank: `ids` (a permutation of 0..n_total-1 over the ranks) and
/// per particle 3-vectors interleaved (x0 y0 z0 x1 ...) and radii.
struct ParticleRows {
    IdView ids;
    std::span<const double> position;         ///< m, 3 per particle
    std::span<const double> velocity;         ///< m/s, 3 per particle
    std::span<const double> angular_velocity; ///< rad/s, 3 per particle
    std::span<const double> radius;           ///< m, 1 per particle
    std::int64_t n_total = 0;                 ///< particles over all ranks
};

/// The owned particles [0, n_owned) of a store as rows (spans into the store: valid while it is
/// not resized). `n_total` is the number of particles over all ranks.
ParticleRows owned_rows(const ParticleStore& store, std::int64_t n_total);

/// /particles/final/{position, velocity, angular_velocity} [N, 3], radius [N] and id [N] (int64,
/// row k holds k), ordered by id, and the group attribute "time" (s) read by xdmf_content().
void write_final_state(H5File& file, const ParticleRows& rows, double time);

/// /particles/trajectory/{position, velocity, angular_velocity} [T, N, 3] and time [T].
class TrajectoryWriter {
public:
    /// Collective: creates the three (empty) series.
    TrajectoryWriter(H5File& file, std::int64_t n_total);
    /// Collective: one frame of all three at simulated time `time` (s).
    void append(const ParticleRows& rows, double time);
    hsize_t frames() const noexcept { return position_.frames(); }

private:
    H5File::Series position_, velocity_, angular_velocity_;
};

} // namespace mw::output
