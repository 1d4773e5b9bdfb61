#pragma once
/// \file
/// Private: the interface between mw::optimise (PETSc-free, linked into every program) and the
/// PETSc/TAO plug-in libmillwear_tao.so (tao_solve.cpp, the only code that links PETSc). The
/// plug-in is dlopen()ed by tao_loader.cpp on the first need (a PetscSession that starts PETSc,
/// or the first solve under a session started on_first_solve), so that a program that never
/// solves never maps PETSc and the ~60 shared libraries it pulls in (15 MB of RSS per process,
/// docs/performance.md §5).
///
/// The entry point is a C symbol returning a table of function pointers. The functions take the
/// project's C++ types by pointer: the plug-in and the program come from one build (same
/// compiler, same headers), which the ABI version and the layout sizes in the table check. No
/// C++ exception crosses the boundary: the plug-in catches them and reports them in a TaoError,
/// and the loader throws the same mw::InputError / mw::RunFailure in the program.
#include "millwear/optimise/objective.hpp"

#include <mpi.h>

#include <cstddef>
#include <span>
#include <string>

namespace mw::optimise::plugin {

/// Raised whenever a function's signature, a type in the table or the meaning of a call changes.
inline constexpr int kAbiVersion = 1;
/// The entry point's name (extern "C").
inline constexpr const char* kEntryName = "millwear_tao_plugin_v1";

/// What a plug-in call failed with (kind none: it did not).
struct TaoError {
    enum class Kind : int { none = 0, input = 1, run = 2 } kind = Kind::none;
    std::string file, key, why; ///< InputError's parts (kind input)
    long long line = 0;
    std::string message; ///< RunFailure's (or any other exception's) message (kind run)
};

/// The table. Every function returns 0 on success and nonzero with *err filled in otherwise.
struct Table {
    int abi_version;
    /// sizeof of the types passed by pointer, as the plug-in was compiled (checked by the loader)
    std::size_t sizeof_table, sizeof_report, sizeof_weights, sizeof_profile, sizeof_grid,
        sizeof_error;
    /// PetscInitialized (1 or 0).
    int (*initialized)();
    /// PETSC_COMM_WORLD = comm, PetscInitializeNoArguments (collective over comm; reads the
    /// PETSC_OPTIONS environment variable like any PETSc program).
    int (*initialize)(MPI_Comm comm, TaoError* err);
    /// Adds `options` to the global options database and to the options every later solve reads.
    int (*insert_options)(const char* options, TaoError* err);
    /// PetscFinalize (PETSc cannot be initialised again afterwards).
    int (*finalize)(TaoError* err);
    int (*solve_2d)(const Profile2D* p, const Real* V, std::size_t nV, const Weights* w, Real y_min,
                    const char* tao_options, SolveReport* out, TaoError* err);
    int (*solve_3d)(MPI_Comm comm, const Grid3D* g, const Real* V, std::size_t nV, const Weights* w,
                    Real y_min, const char* tao_options, SolveReport* out, TaoError* err);
};

using EntryFn = const Table* (*)();

} // namespace mw::optimise::plugin
