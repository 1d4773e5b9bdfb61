mw_add_test(NAME test_engine SOURCES test_engine.cpp LIBS mw::sim RANKS 1 2 LABELS engine
            TIMEOUT 600)
mw_add_test(NAME test_run SOURCES test_run.cpp LIBS mw::sim RANKS 1 2 LABELS engine)

# The command line: exit codes and messages (README "Using it", docs/robustness.md).
set(EXPECT ${PROJECT_SOURCE_DIR}/tests/support/expect.sh)
set(DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
add_test(NAME cli.dt_above_limit_refused
         COMMAND ${EXPECT} 2 "scene\\.dt.*(stability limit|must be <=)" -- $<TARGET_FILE:millwear> check
                 ${DATA}/dt_too_large.toml)
add_test(NAME cli.run_dt_above_limit_refused
         COMMAND ${EXPECT} 2 "scene\\.dt" -- $<TARGET_FILE:millwear> run ${DATA}/dt_too_large.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/never.h5)
add_test(NAME cli.hertz_rigid_wall_accepted
         COMMAND ${EXPECT} 0 "critical dt scale: 0\\.000262961 s \\(Hertz" -- $<TARGET_FILE:millwear> check
                 ${DATA}/hertz_rigid_wall.toml)
add_test(NAME cli.missing_case_file
         COMMAND ${EXPECT} 2 "no_such_case\\.toml" -- $<TARGET_FILE:millwear> check
                 ${DATA}/no_such_case.toml)
add_test(NAME cli.bad_override
         COMMAND ${EXPECT} 2 "scene\\.dt_fraction" -- $<TARGET_FILE:millwear> check
                 ${DATA}/drop.toml --set scene.dt_fraction=0.9)
add_test(NAME cli.check_generic
         COMMAND ${EXPECT} 0 "particles: 4" -- $<TARGET_FILE:millwear> check ${DATA}/drop.toml)
add_test(NAME cli.run_generic.np2
         COMMAND ${EXPECT} 0 "wrote" -- ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2
                 ${MW_MPIEXEC_EXTRA_FLAGS} $<TARGET_FILE:millwear> run ${DATA}/drop.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/drop_np2.h5)
set_tests_properties(cli.dt_above_limit_refused cli.run_dt_above_limit_refused
  cli.hertz_rigid_wall_accepted
  cli.missing_case_file cli.bad_override cli.check_generic cli.run_generic.np2
  PROPERTIES LABELS "cli" TIMEOUT 120)
set_tests_properties(cli.run_generic.np2 PROPERTIES PROCESSORS 2)
mw_add_test(NAME test_mill SOURCES test_mill.cpp LIBS mw::sim RANKS 1 2 LABELS engine mill
            TIMEOUT 600)
mw_add_test(NAME test_checkpoint SOURCES test_checkpoint.cpp LIBS mw::sim RANKS 1 2
            LABELS engine checkpoint TIMEOUT 600)
mw_add_test(NAME test_wear_cycle
            SOURCES test_wear_cycle.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS engine wear TIMEOUT 600)
target_include_directories(test_wear_cycle PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
# the ParaView series of the worn lifter, OUT.wear.xdmf (issue 27 item 5)
mw_add_test(NAME test_wear_xdmf
            SOURCES test_wear_xdmf.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS wear output TIMEOUT 600)
target_include_directories(test_wear_xdmf PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
mw_add_test(NAME test_wear_table
            SOURCES test_wear_table.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS engine wear checkpoint TIMEOUT 600)
target_include_directories(test_wear_table PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
mw_add_test(NAME test_wear_failure SOURCES test_wear_failure.cpp LIBS mw::sim RANKS 1 2
            LABELS engine wear checkpoint TIMEOUT 600)
mw_add_test(NAME test_spectra SOURCES test_spectra.cpp LIBS mw::sim RANKS 1 2 LABELS engine)
mw_add_test(NAME test_surrogate_run
            SOURCES test_surrogate_run.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS wear TIMEOUT 300)
target_include_directories(test_surrogate_run PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
mw_add_test(NAME test_wear_law SOURCES test_wear_law.cpp LIBS mw::sim mw::optimise RANKS 1 2
            LABELS wear TIMEOUT 300)
mw_add_test(NAME test_ball_wear SOURCES test_ball_wear.cpp LIBS mw::sim RANKS 1 2
            LABELS engine wear TIMEOUT 300)
mw_add_test(NAME test_scene_plan SOURCES test_scene_plan.cpp LIBS mw::sim RANKS 1 2
            LABELS engine plan TIMEOUT 300)
mw_add_test(NAME test_lifters_from
            SOURCES test_lifters_from.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS engine wear lifters TIMEOUT 600)
target_include_directories(test_lifters_from PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
mw_add_test(NAME test_hold_filling SOURCES test_hold_filling.cpp LIBS mw::sim RANKS 1
            LABELS charge mill TIMEOUT 300)
mw_add_test(NAME test_energy SOURCES test_energy.cpp LIBS mw::sim RANKS 1 2 LABELS engine)
mw_add_test(NAME test_wall_contacts SOURCES test_wall_contacts.cpp LIBS mw::sim RANKS 1
            LABELS engine wall)
mw_add_test(NAME test_results SOURCES test_results.cpp LIBS mw::sim RANKS 1 LABELS results
            TIMEOUT 60)
# mixed lifters with a wear cycle: each kind on its own lifters' energies (issue 26)
mw_add_test(NAME test_wear_kinds
            SOURCES test_wear_kinds.cpp ${PROJECT_SOURCE_DIR}/src/apps/profile_solver.cpp
            LIBS mw::sim mw::optimise RANKS 1 2 LABELS wear checkpoint TIMEOUT 600)
target_include_directories(test_wear_kinds PRIVATE ${PROJECT_SOURCE_DIR}/src/apps)
