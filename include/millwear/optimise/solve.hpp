#pragma once
/// \file
/// Profile update by PETSc/TAO (PHYSICS.md §7): minimise S^2 subject to y_min <= y' <= y (or no
/// upper bound with NegativeWear::penalty), fixed nodes where no adjacent cell got energy, and in
/// 3D the coplanarity equalities when Coplanarity::enforce. PETSc stays inside
/// src/optimise/*.cpp; this header is PETSc-free.
#include "millwear/optimise/objective.hpp"

#include <mpi.h>

#include <span>
#include <string>

namespace mw::optimise {

/// RAII PETSc initialisation. If PETSc is not yet initialised, sets PETSC_COMM_WORLD = comm,
/// initialises it, inserts `options` (e.g. "-tao_type bqnls -tao_gatol 1e-10") into the global
/// options database and finalises it in the destructor; if PETSc was already initialised, only
/// inserts the options and leaves finalisation to whoever initialised it. MPI must be initialised.
/// PETSc 3.18 cannot be initialised again after PetscFinalize (TAO's types stay unregistered), so
/// keep one owning session for the life of the program (e.g. in main, between MPI_Init and
/// MPI_Finalize); nested sessions are free.
class PetscSession {
public:
    explicit PetscSession(MPI_Comm comm = MPI_COMM_WORLD, const std::string& options = "");
    ~PetscSession();
    PetscSession(const PetscSession&) = delete;
    PetscSession& operator=(const PetscSession&) = delete;
    /// True when this object initialised PETSc (and will finalise it).
    bool owns() const noexcept { return owns_; }
    /// Whether PETSc is initialised now.
    static bool initialized();

private:
    bool owns_ = false;
};

/// 2D profile update. V: one volume per cell (m^3). y_min: lowest allowed height (m).
/// tao_options: extra PETSc options for this solve only, e.g. "-tao_type blmvm -tao_max_it 500".
/// Defaults: TAOBNLS (bounded Newton, Hessian by coloured differences of the analytic gradient,
/// direct LU steps), gatol 1e-9 (thesis units), max 1000 iterations. Needs a live PETSc
/// (PetscSession); throws mw::RunFailure otherwise.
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
