#pragma once
/// \file
/// Running a case end to end: scene → engine → (settle, record) → results file. The `millwear`
/// command is a thin wrapper over these.
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/sim/wear_cycle.hpp"

#include <mpi.h>

#include <filesystem>
#include <iosfwd>
#include <optional>

namespace mw::sim {

struct RunOptions {
    std::filesystem::path output;                ///< result file; empty: the case's output.file
    std::optional<std::filesystem::path> resume; ///< checkpoint to continue from
    bool progress = true;                        ///< progress lines on rank 0 (stderr)
    std::int64_t stop_after = 0; ///< > 0: checkpoint and stop after this many steps (batch queues)
    /// > 0: run at dt = force_dt_fraction * 2 sqrt(m_min/k_n) even beyond the validated limit
    /// (0.5) that the case loader enforces: for stress tests of the blow-up detection
    /// (`millwear run --force-dt-fraction`, docs/robustness.md). The run prints a warning.
    Real force_dt_fraction = 0;
    /// The profile update of the wear cycle; a case with [wear] needs one (the `millwear`
    /// command passes one built on PETSc/TAO).
    ProfileSolver solver;
};

/// A run stopped by SIGINT or SIGTERM after writing its checkpoint (exit status 1).
class Interrupted : public RunFailure {
public:
    using RunFailure::RunFailure;
};

/// Runs the case; collective over `comm`. Throws InputError (exit 2) or other exceptions (exit 1).
void run_case(MPI_Comm comm, const io::CaseSpec& c, const RunOptions& opt);

/// `millwear check`: validates the whole scene (builds it, inserts the charge) and prints balls
/// per size, total mass, dt and the critical dt, steps per revolution, a memory estimate and an
/// estimated time per revolution on this machine. Runs no time step of the case itself.
void check_case(MPI_Comm comm, const io::CaseSpec& c, std::ostream& out);

} // namespace mw::sim
