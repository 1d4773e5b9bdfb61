#pragma once
/// \file
/// Running a case end to end: scene → engine → (settle, record) → results file. The `millwear`
/// command is a thin wrapper over these.
#include "millwear/core/error.hpp"
#include "millwear/io/case.hpp"
#include "millwear/sim/provenance.hpp"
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
    /// Where the run comes from, written to the result's /provenance: the `millwear` command
    /// fills in the command line, the overrides and the case text; the run adds the resolved
    /// case, the checkpoints it resumed from and the machine.
    Provenance provenance;
};

/// A run stopped by SIGINT or SIGTERM after writing its checkpoint (exit status 1).
class Interrupted : public RunFailure {
public:
    using RunFailure::RunFailure;
};

/// Runs the case; collective over `comm`. Counts the case first (check_scale: prints its scale
/// on rank 0 and refuses one that cannot fit before building anything). Throws InputError
/// (exit 2) or other exceptions (exit 1). A wear update that fails (invalid worn mesh, solver not
/// converged) throws RunFailure after writing the result so far and OUT.failed.h5, naming the
/// checkpoint to resume (docs/robustness.md "A failed wear step").
void run_case(MPI_Comm comm, const io::CaseSpec& c, const RunOptions& opt);

/// The table against lifter age of a run with wear steps, one CSV row per step, beside its
/// result file: OUT.h5 -> OUT.wear.csv (docs/output.md "/wear table"; rank 0 rewrites it after
/// every completed wear step).
std::filesystem::path wear_table_path(const std::filesystem::path& result);

/// `millwear check`: first the scale, counted before anything grows with the balls
/// (check_scale: a case that cannot fit is refused with InputError), then the whole scene as a
/// run builds it (the charge placed: every check), and prints (rank 0) what it builds: the mill
/// and its speed, the lifters and wear cells, the charge per size, the contact and its overlaps,
/// dt, the steps of every window, the wear plan, the memory estimate against the host and the
/// run time from this machine's rate on a dense bed (docs/case-reference.md, "millwear check").
/// Runs no time step of the case itself. The same on every rank count; collective.
void check_case(MPI_Comm comm, const io::CaseSpec& c, std::ostream& out);

} // namespace mw::sim
