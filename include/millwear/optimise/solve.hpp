#pragma once
/// \file
/// Profile update by PETSc/TAO (docs/physics.md §7): minimise S^2 subject to y_min <= y' <= y (or
/// no upper bound with NegativeWear::penalty), fixed nodes where no adjacent cell got energy, and
/// in 3D the coplanarity equalities when Coplanarity::enforce. PETSc stays inside the plug-in
/// libmillwear_tao.so (src/optimise/tao_solve.cpp), loaded at run time; this header and the
/// library mw::optimise are PETSc-free.
#include "millwear/optimise/objective.hpp"

#include <mpi.h>

#include <span>
#include <string>

namespace mw::optimise {

/// RAII PETSc initialisation. PETSc lives in a plug-in, libmillwear_tao.so, that is loaded
/// (dlopen) only when PETSc is started, so a program that never solves never maps PETSc and the
/// libraries it pulls in (tao_plugin_path() says where it is looked for).
///
/// Start::now: loads the plug-in and, if PETSc is not yet initialised, sets PETSC_COMM_WORLD =
/// comm, initialises it (collective over comm) and finalises it in the destructor; if PETSc was
/// already initialised (or a lazy session is waiting, see below), it is started on that
/// session's behalf and this one only inserts `options` (e.g. "-tao_type bqnls -tao_gatol
/// 1e-10") into the global options database and leaves finalisation to the owner.
/// Start::on_first_solve: loads nothing and starts nothing now; the first solve_2d/solve_3d (or
/// the first Start::now session) while it lives loads the plug-in and initialises PETSc on comm
/// with `options` (that first solve must then be called on every rank of comm); the destructor
/// finalises PETSc if it was started. This is what `millwear` uses: `millwear run` without a
/// wear step never loads PETSc.
/// MPI must be initialised, and the owning session must end before MPI_Finalize. PETSc 3.18
/// cannot be initialised again after PetscFinalize (TAO's types stay unregistered), so keep one
/// owning session for the life of the program (e.g. in main, between MPI_Init and MPI_Finalize);
/// nested sessions are free. A missing or unloadable plug-in throws mw::RunFailure naming the
/// files searched.
class PetscSession {
public:
    enum class Start { now, on_first_solve };
    explicit PetscSession(MPI_Comm comm = MPI_COMM_WORLD, const std::string& options = "",
                          Start start = Start::now);
    ~PetscSession();
    PetscSession(const PetscSession&) = delete;
    PetscSession& operator=(const PetscSession&) = delete;
    /// True when this object initialised PETSc, or (Start::on_first_solve) will at the first
    /// solve, and will finalise it.
    bool owns() const noexcept { return owns_; }
    /// Whether PETSc is initialised now (false while the plug-in is not loaded).
    static bool initialized();
    /// Whether the PETSc/TAO plug-in is loaded in this process.
    static bool plugin_loaded();

private:
    bool owns_ = false;
    bool lazy_ = false; ///< started on_first_solve
};

/// The PETSc/TAO plug-in this process loads (or has loaded): the value of the environment
/// variable MILLWEAR_TAO_PLUGIN when set, else the first existing of libmillwear_tao.so next to
/// the executable, in <exe dir>/../<libdir>/millwear/ (an installed millwear), in the build tree
/// and in the configured install directory. Loads nothing. Throws mw::RunFailure naming the
/// files searched when none exists (a run with a wear step checks this before it starts).
std::string tao_plugin_path();

/// 2D profile update. V: one volume per cell (m^3). y_min: lowest allowed height (m).
/// tao_options: extra PETSc options for this solve only, e.g. "-tao_type blmvm -tao_max_it 500".
/// Defaults: TAOBNLS (bounded Newton, Hessian by coloured differences of the analytic gradient,
/// direct LU steps), gatol 1e-9 (thesis units), max 1000 iterations. Needs a live PetscSession
/// (started now or on_first_solve); throws mw::RunFailure otherwise.
SolveReport solve_2d(const Profile2D& p, std::span<const Real> V, const Weights& w, Real y_min,
                     const std::string& tao_options = "");

/// 3D update on `comm`: the unknowns are a Vec split along z, rank r owning the node columns
/// j in [r (m+1) / P, (r+1) (m+1) / P). Every rank passes the full grid and V and gets the full
/// report. TAOBNLS with a distributed Hessian (MUMPS LU on > 1 rank). Coplanarity::enforce: the
/// linear equalities y'(i,j) - y'(i+1,j) + y'(i+1,j+1) - y'(i,j+1) = 0 to 1e-10 m by the method
/// of multipliers around TAOBNLS (default), or by TAOALMM (Weights::enforce_method = almm).
SolveReport solve_3d(MPI_Comm comm, const Grid3D& g, std::span<const Real> V, const Weights& w,
                     Real y_min, const std::string& tao_options = "");

/// The first node column owned by rank r of P for a grid of m1 = m + 1 columns (r = P gives m1).
inline int first_column(int m1, int rank, int size) {
    return static_cast<int>((static_cast<long long>(m1) * rank) / size);
}

} // namespace mw::optimise
