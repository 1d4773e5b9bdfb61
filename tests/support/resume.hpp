#pragma once
/// \file
/// The second half of the tests' "stopped, then resumed" runs: continue a run that `opt` stopped
/// with `stop_after`, from its checkpoint, to the end (collective).
#include "millwear/io/case.hpp"
#include "millwear/sim/checkpoint.hpp"
#include "millwear/sim/run.hpp"

#include <mpi.h>

namespace mw::test {

/// Clears `opt.stop_after`, resumes from the checkpoint of `opt.output` and runs `c` to its end.
inline void resume_to_end(const io::CaseSpec& c, sim::RunOptions& opt) {
    opt.stop_after = 0;
    opt.resume = sim::checkpoint_path(opt.output);
    sim::run_case(MPI_COMM_WORLD, c, opt);
}

} // namespace mw::test
