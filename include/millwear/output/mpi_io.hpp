#pragma once
/// \file
/// The MPI-IO implementation under the HDF5 files (docs/output.md, "MPI-IO").
#include <cstdlib>

namespace mw::output {

/// Call before MPI_Init. With Open MPI, takes ROMIO as the MPI-IO component unless the user chose
/// one (`OMPI_MCA_io`, which `mpirun --mca io ...` sets as well): `OMPI_MCA_io=^ompio`. OMPIO's
/// shared-file-pointer component `sm` keeps a named semaphore per file name in /dev/shm
/// (`sem.OMPIO_<name>`) and takes it at each file open; a process killed while it holds it
/// leaves it taken, and from then on every run on that machine that opens a file of that name
/// waits forever (tests/stress/kill_run.py kills runs with SIGKILL inside file opens, and a run
/// opens its result file again at each checkpoint). ROMIO keeps no such state. Other MPI
/// libraries ignore the variable.
inline void prefer_romio() {
    setenv("OMPI_MCA_io", "^ompio", /*overwrite=*/0);
}

} // namespace mw::output
