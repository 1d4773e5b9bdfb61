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
# the same profile from the update split along z over 2 ranks as from the serial solve, on the
# recorded map (the test case is hidden from the 1-rank run: it needs 2 ranks to compare)
add_test(NAME test_optimise_worn_lifter.ranks.np2
         COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MW_MPIEXEC_EXTRA_FLAGS}
                 ${MPIEXEC_PREFLAGS} $<TARGET_FILE:test_optimise_worn_lifter> ${MPIEXEC_POSTFLAGS}
                 "[ranks]")
set_tests_properties(test_optimise_worn_lifter.ranks.np2 PROPERTIES PROCESSORS 2
                     LABELS "optimise;mpi;np2" TIMEOUT 300 WORKING_DIRECTORY
                     ${CMAKE_CURRENT_BINARY_DIR})
