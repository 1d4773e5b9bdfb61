#pragma once
/// \file
/// Checkpoints of a run (docs/robustness.md "Checkpoints and resume", `output.checkpoint_every`):
/// everything the time loop needs to continue — particles with their forces, contact history, slab
/// bounds and per-rank order, the booked energies and records, the samplers — in one HDF5 file
/// written atomically (temporary name, then rename), so a kill at any moment leaves the previous
/// complete checkpoint readable. Resuming on the same number of ranks continues bit for bit; on
/// another number of ranks the particles are redistributed by slab and the run continues, not bit
/// for bit (the force sums change order).
#include "millwear/sim/engine.hpp"
#include "millwear/sim/results.hpp"

#include <filesystem>

namespace mw::sim {

/// What the driver adds to a checkpoint beyond the engine and the recorder.
struct CheckpointMeta {
    std::int64_t loop_step = 0; ///< steps of the run's time loop done (for the wear cycle: of this
                                ///< wear step's DEM run)
    std::int64_t wear_step = 0; ///< wear steps completed
    std::string case_file;      ///< the case it belongs to
    EnergyState e0;             ///< energies at the start of the run (for the energy balance)
    std::vector<Real> extra;    ///< the driver's own state (wear cycle), same on every rank
    /// trajectory frames the result file held when the checkpoint was written; they are kept in
    /// `trajectory_file` (a copy of the unfinished result file, named in the same folder)
    std::int64_t trajectory_frames = 0;
    std::string trajectory_file; ///< file name of that copy ("" without trajectory frames)
    /// read_checkpoint(): contacts with lifters and static meshes of a checkpoint older than
    /// format 8 that were not carried over (their keys were list positions; the contacts start
    /// afresh), summed over the ranks
    std::int64_t dropped_mesh_contacts = 0;
    /// the checkpoints the run had resumed from before this one, one line each, oldest first
    /// (provenance of the result; "" for a run from the start)
    std::string resume_chain;
    // read back only (what the file says of itself): engine step, time [s], when written, its
    // format version
    std::int64_t step = 0;
    Real time = 0;
    std::string written_utc;
    std::int64_t format_version = 0;
};

/// Collective. Writes `path` atomically; changes nothing in the run (a run that checkpoints
/// follows the same trajectory as one that does not).
void write_checkpoint(const std::filesystem::path& path, Engine& eng, const RunRecorder& rec,
                      const CheckpointMeta& meta);

/// Collective. Restores `eng` and `rec` (built from the same case) from `path`; returns the meta.
/// Throws InputError naming the file when it is not a checkpoint of this case.
CheckpointMeta read_checkpoint(const std::filesystem::path& path, Engine& eng, RunRecorder& rec);

/// Rows of the contact history that write_checkpoint() and read_checkpoint() hold at a time (the
/// history is never held whole beside the engine's own: peak memory, docs/performance.md §5);
/// default 2,048. Tests set a small one to cover several blocks. Returns the previous value;
/// std::invalid_argument for 0. Set the same value on every rank.
std::size_t set_checkpoint_block_rows(std::size_t rows);

/// Default checkpoint path of a result file: OUT.h5 -> OUT.ckpt.h5
std::filesystem::path checkpoint_path(const std::filesystem::path& result);

/// The trajectory frames kept beside one checkpoint: OUT.ckpt.h5 -> OUT.ckpt.frames-TAG.h5, TAG
/// unique to that checkpoint (its step and the run's start time), so that a kill between writing
/// the frames and the checkpoint never pairs a checkpoint with another checkpoint's frames.
std::filesystem::path trajectory_frames_path(const std::filesystem::path& checkpoint,
                                             const std::string& tag);

/// What a checkpoint says of its trajectory frames: how many, and the file that holds them
/// (empty path: none).
struct CheckpointFrames {
    std::int64_t frames = 0;
    std::filesystem::path file;
};
/// Collective: read before the run's result file is created. InputError as read_checkpoint(),
/// and when a checkpoint with frames names no frames file.
CheckpointFrames checkpoint_trajectory(MPI_Comm comm, const std::filesystem::path& checkpoint);

/// The diagnostic dump of a failed run (blow-up, escaped balls): OUT.h5 -> OUT.failed.h5
std::filesystem::path failure_dump_path(const std::filesystem::path& result);

} // namespace mw::sim
