# optimise: S^2 objectives (plain C++) and their PETSc/TAO solution (PETSc only in tao_solve.cpp).
mw_module(NAME optimise
  SOURCES objective.cpp tao_solve.cpp
  PUBLIC mw::core MPI::MPI_CXX
  PRIVATE PkgConfig::PETSC fmt::fmt)
