# tests of module optimise
mw_add_test(NAME test_optimise_objective SOURCES test_objective.cpp
            LIBS mw::optimise LABELS optimise unit TIMEOUT 60)
mw_add_test(NAME test_optimise_cgal_volume SOURCES test_cgal_volume.cpp
            LIBS mw::optimise mw::liner LABELS optimise unit TIMEOUT 60)
mw_add_test(NAME test_optimise_solve SOURCES test_solve.cpp
            LIBS mw::optimise RANKS 1 2 LABELS optimise mpi TIMEOUT 120)
mw_add_test(NAME test_optimise_bounds SOURCES test_bounds.cpp
            LIBS mw::optimise RANKS 1 2 LABELS optimise mpi TIMEOUT 120)
# the PETSc/TAO plug-in is loaded on demand (no petsc_listener.hpp here: nothing starts PETSc early)
mw_add_test(NAME test_optimise_plugin SOURCES test_plugin.cpp
            LIBS mw::optimise RANKS 1 2 LABELS optimise mpi TIMEOUT 120)
# a worn 3D lifter is always valid: recorded and adversarial Lethabo full3d maps (issue 27)
mw_add_test(NAME test_optimise_worn_lifter SOURCES test_worn_lifter.cpp
            LIBS mw::optimise mw::liner mw::wear LABELS optimise TIMEOUT 300)
