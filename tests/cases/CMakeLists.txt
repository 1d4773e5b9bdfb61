# The thesis' mill cases (cases/**/*.toml) and the refusal of bad mill geometry, through the
# `millwear` command line (exit 0 success, 2 bad input naming file and key: README "Using it").
# Each case is checked as written; some are also run tiny (a few hundred balls, a few hundred
# steps) by --set overrides, under mpirun -np 2 for two of them. No file(GLOB): every case is named.
set(EXPECT ${CMAKE_CURRENT_SOURCE_DIR}/../support/expect.sh)
set(CASES ${CMAKE_CURRENT_SOURCE_DIR}/../../cases)
set(DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(MW_CASE_TESTS)

# ---- every case file passes `check` and prints its ball count ------------------------------
# name, path under cases/, the ball count `check` prints for the file as written.
set(MW_CASE_FILES
    moys2001.mill50 moys2001/mill50.toml
    moys2001.mill60 moys2001/mill60.toml
    valderrama1996.deflector valderrama1996/deflector.toml
    valderrama1996.no_deflector valderrama1996/no_deflector.toml
    lethabo.slice lethabo/slice.toml
    lethabo.full3d lethabo/full3d.toml
    lethabo.pattern lethabo/pattern.toml
    lethabo.pattern_life lethabo/pattern_life.toml
    kendal.unworn kendal/unworn.toml
    kendal.life kendal/life.toml
    kendal.worn kendal/worn.toml
    kendal.shimmed kendal/shimmed.toml
    matimba.slice matimba/slice.toml
    matimba.unworn matimba/unworn.toml
    ballwear600.mill ballwear600/mill.toml)
list(LENGTH MW_CASE_FILES n_items)
math(EXPR last "${n_items} - 1")
foreach(i RANGE 0 ${last} 2)
  math(EXPR j "${i} + 1")
  list(GET MW_CASE_FILES ${i} name)
  list(GET MW_CASE_FILES ${j} path)
  add_test(NAME cases.check.${name}
           COMMAND ${EXPECT} 0 "particles: [1-9][0-9]*" -- $<TARGET_FILE:millwear> check
                   ${CASES}/${path})
  list(APPEND MW_CASE_TESTS cases.check.${name})
endforeach()

# The ball counts the cases are built for (README.md of each case): J and porosity give them.
add_test(NAME cases.count.valderrama1996
         COMMAND ${EXPECT} 0 "particles: 1014$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/valderrama1996/no_deflector.toml)
add_test(NAME cases.count.lethabo_full3d
         COMMAND ${EXPECT} 0 "particles: 183684$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/lethabo/full3d.toml)
# The tiny runs below rely on charge.count replacing the file's charge.filling.
add_test(NAME cases.count.override
         COMMAND ${EXPECT} 0 "particles: 300$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/lethabo/full3d.toml --set charge.count=300)
# Kendal holds J on the free volume: 1705 balls, 110 fewer than J of pi R^2 L.
add_test(NAME cases.count.kendal_held
         COMMAND ${EXPECT} 0 "particles: 1705$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/kendal/unworn.toml)
# ballwear600: equal numbers of the four sizes (cases/ballwear600/README.md)
add_test(NAME cases.count.ballwear600
         COMMAND ${EXPECT} 0 "size class 3: d = 10 mm, 471 balls" -- $<TARGET_FILE:millwear> check
                 ${CASES}/ballwear600/mill.toml)
# the worn-out lifter of the Kendal study holds 73 balls less volume than J of pi R^2 L takes
# (1742 balls); shimmed by 50 mm it takes back what it lost (1705, the unworn count)
add_test(NAME cases.count.kendal_worn_held
         COMMAND ${EXPECT} 0 "particles: 1742$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/kendal/worn.toml)
add_test(NAME cases.count.kendal_shimmed_held
         COMMAND ${EXPECT} 0 "particles: 1705$" -- $<TARGET_FILE:millwear> check
                 ${CASES}/kendal/shimmed.toml)
list(APPEND MW_CASE_TESTS cases.count.kendal_worn_held cases.count.kendal_shimmed_held)
list(APPEND MW_CASE_TESTS cases.count.valderrama1996 cases.count.lethabo_full3d
     cases.count.override cases.count.ballwear600 cases.count.kendal_held)

# ---- tiny runs ------------------------------------------------------------------------------
# Overrides: 300 balls (charge.count replaces the case's charge.filling), short windows; the wear
# cases keep their [wear] cycle (one window and one profile update per wear step). The output goes
# to the build folder.
set(TINY --set charge.count=300)
# Valderrama: 162,722 steps per revolution. A window must let the balls fall from the initial
# lattice onto the lifters, else no cell gets energy and the calibration stops ("the weighted
# energy of all cells is 0"): 0.05 + 0.05 rev = 16,272 steps per wear step, 5 steps.
set(TINY_LAB ${TINY} --set run.settle_revolutions=0.05 --set run.record_revolutions=0.05)
# On 2 ranks the 5 mm slice is split along z into slabs thinner than a ball: every step exchanges
# halos and the run is about 10 times slower than on 1 rank (measured 69 s against 7 s for the
# window above). The 2-rank run is one wear step of 0.04 + 0.02 rev (9,763 steps).
set(TINY_LAB_NP2 ${TINY} --set run.settle_revolutions=0.04 --set run.record_revolutions=0.02
    --set wear.steps=1)
# Eskom: 16,914 (Lethabo) and 17,132 (Matimba) steps per revolution -> 0.03 rev = 507, 514 steps
# per wear step. The full 3D Lethabo mill is cut to 2 wear steps (its 8 took 36 s on 2 ranks).
set(TINY_ESKOM ${TINY} --set run.settle_revolutions=0.01 --set run.record_revolutions=0.02)
set(TINY_ESKOM_3D ${TINY_ESKOM} --set wear.steps=2)
# Moys (no [wear]): 157,225 steps per revolution -> 0.003 rev = 472 steps.
set(TINY_MOYS ${TINY} --set run.settle_revolutions=0.001 --set run.record_revolutions=0.002)
set(MPI2 ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MW_MPIEXEC_EXTRA_FLAGS})

add_test(NAME cases.run.valderrama1996.deflector.np2
         COMMAND ${EXPECT} 0 "wear step 1/1: W = " -- ${MPI2} $<TARGET_FILE:millwear> run
                 ${CASES}/valderrama1996/deflector.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/valderrama_deflector_np2.h5 ${TINY_LAB_NP2})
add_test(NAME cases.run.lethabo.slice.np2
         COMMAND ${EXPECT} 0 "wear step 8/8: W = " -- ${MPI2} $<TARGET_FILE:millwear> run
                 ${CASES}/lethabo/slice.toml -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_slice_np2.h5
                 ${TINY_ESKOM} --set wear.steps=8)
add_test(NAME cases.run.valderrama1996.no_deflector
         COMMAND ${EXPECT} 0 "wear step 5/5: W = " -- $<TARGET_FILE:millwear> run
                 ${CASES}/valderrama1996/no_deflector.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/valderrama_no_deflector.h5 ${TINY_LAB})
# 300 balls for 0.02 revolution leave most of the 903 cells without energy, and with enforced
# coplanarity the fixed nodes hold their rows and columns: the multiplier rounds stop at their
# cap (residual ~1e-6 m), which the case takes here (a smoke test of the 3D pipeline); a real run
# keeps wear.require_convergence = true
add_test(NAME cases.run.lethabo.full3d.np2
         COMMAND ${EXPECT} 0 "wear step 2/2: W = " -- ${MPI2} $<TARGET_FILE:millwear> run
                 ${CASES}/lethabo/full3d.toml -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_full3d_np2.h5
                 ${TINY_ESKOM_3D} --set wear.require_convergence=false)
add_test(NAME cases.run.matimba.slice
         COMMAND ${EXPECT} 0 "wear step 5/5: W = " -- $<TARGET_FILE:millwear> run
                 ${CASES}/matimba/slice.toml -o ${CMAKE_CURRENT_BINARY_DIR}/matimba_slice.h5
                 ${TINY_ESKOM} --set wear.steps=5)
add_test(NAME cases.run.moys2001.mill60
         COMMAND ${EXPECT} 0 "wrote" -- $<TARGET_FILE:millwear> run
                 ${CASES}/moys2001/mill60.toml -o ${CMAKE_CURRENT_BINARY_DIR}/moys60.h5
                 ${TINY_MOYS})
# ballwear600: 87,540 steps per revolution at 60 % -> 0.005 rev = 438 steps; the /balls
# group holds the energies per ball, per unit surface and volume of its four classes.
add_test(NAME cases.run.ballwear600
         COMMAND ${EXPECT} 0 "wrote" -- $<TARGET_FILE:millwear> run
                 ${CASES}/ballwear600/mill.toml -o ${CMAKE_CURRENT_BINARY_DIR}/ballwear600.h5
                 ${TINY} --set run.settle_revolutions=0.002 --set run.record_revolutions=0.003)
# The semi-empirical wear model on the tiny Lethabo life above: fit it, then run the case's 8
# steps with its energies (wear.energies = "surrogate", no DEM).
add_test(NAME cases.surrogate.fit_lethabo
         COMMAND ${EXPECT} 0 "impact +a = .* observations" -- $<TARGET_FILE:millwear> surrogate
                 fit ${CMAKE_CURRENT_BINARY_DIR}/lethabo_slice_np2.h5 -o
                 ${CMAKE_CURRENT_BINARY_DIR}/lethabo_tiny_surrogate.toml)
add_test(NAME cases.surrogate.run_lethabo
         COMMAND ${EXPECT} 0 "surrogate wear step 8/8: W = " -- $<TARGET_FILE:millwear> run
                 ${CASES}/lethabo/slice.toml -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_surrogate.h5
                 --set wear.energies=surrogate --set wear.steps=8
                 --set wear.surrogate=${CMAKE_CURRENT_BINARY_DIR}/lethabo_tiny_surrogate.toml)
# The model fitted on the case's DEM life (cases/lethabo/README.md, "Surrogate model").
add_test(NAME cases.surrogate.run_lethabo_fitted
         COMMAND ${EXPECT} 0 "surrogate wear step 8/8: W = " -- $<TARGET_FILE:millwear> run
                 ${CASES}/lethabo/slice.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/lethabo_surrogate_fitted.h5
                 --set wear.energies=surrogate --set wear.surrogate=surrogate.toml
                 --set wear.steps=8)
# The wear law from the command a user types (docs/wear.md §6), on the fitted surrogate energies
# (no DEM): calibrate on Lethabo's 38.5 % at 57,726 h, then the case with that law predicts the
# same life; a law file with a bad unit is refused with exit 2 naming the file and the key.
add_test(NAME cases.law.calibrate_lethabo_surrogate
         COMMAND ${EXPECT} 0 "wear law .*W = .* measured life 57726 h" -- $<TARGET_FILE:millwear>
                 calibrate ${CASES}/lethabo/slice.toml --measured-life 57726
                 --measured area_fraction=0.385 -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_law.toml
                 --result ${CMAKE_CURRENT_BINARY_DIR}/lethabo_law_calibrate.h5
                 --set wear.energies=surrogate --set wear.surrogate=surrogate.toml)
add_test(NAME cases.law.predict_lethabo_surrogate
         COMMAND ${EXPECT} 0 "lifter life: 57,72[67] h \\(area loss 38.5 % reached during step"
                 -- $<TARGET_FILE:millwear> run ${CASES}/lethabo/slice.toml
                 -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_law_predict.h5
                 --set wear.energies=surrogate --set wear.surrogate=surrogate.toml
                 --set wear.law=${CMAKE_CURRENT_BINARY_DIR}/lethabo_law.toml)
set_tests_properties(cases.law.calibrate_lethabo_surrogate PROPERTIES FIXTURES_SETUP lethabo_law)
set_tests_properties(cases.law.predict_lethabo_surrogate PROPERTIES FIXTURES_REQUIRED lethabo_law)
add_test(NAME cases.law.bad_unit
         COMMAND ${EXPECT} 2 "bad_law_unit\\.toml:[0-9]+: W_unit: must be \"m\\^3/J\""
                 -- $<TARGET_FILE:millwear> check ${CASES}/lethabo/slice.toml
                 --set wear.law=${DATA}/bad_law_unit.toml)
set_tests_properties(cases.run.lethabo.slice.np2 PROPERTIES FIXTURES_SETUP lethabo_tiny)
set_tests_properties(cases.surrogate.fit_lethabo PROPERTIES FIXTURES_REQUIRED lethabo_tiny
                     FIXTURES_SETUP lethabo_tiny_surrogate)
set_tests_properties(cases.surrogate.run_lethabo PROPERTIES FIXTURES_REQUIRED
                     lethabo_tiny_surrogate)
list(APPEND MW_CASE_TESTS cases.run.ballwear600 cases.surrogate.fit_lethabo
     cases.surrogate.run_lethabo cases.surrogate.run_lethabo_fitted
     cases.law.calibrate_lethabo_surrogate cases.law.predict_lethabo_surrogate cases.law.bad_unit)
set(MW_CASE_RUNS cases.run.valderrama1996.deflector.np2 cases.run.lethabo.slice.np2
    cases.run.valderrama1996.no_deflector cases.run.lethabo.full3d.np2 cases.run.matimba.slice
    cases.run.moys2001.mill60)
list(APPEND MW_CASE_TESTS ${MW_CASE_RUNS})
set_tests_properties(cases.run.valderrama1996.deflector.np2 cases.run.lethabo.slice.np2
                     cases.run.lethabo.full3d.np2 PROPERTIES PROCESSORS 2)

# ---- bad mill geometry: exit 2, the message names the file and the key ----------------------
# name, file under data/, regex on the message (no unbalanced "[" or "]": CMake lists would
# group the items across them).
set(MW_BAD_GEOMETRY
    decreasing_s decreasing_s.toml "decreasing_s\\.csv:5: s_mm: .*increase"
    wider_than_pitch wider_than_pitch.toml "wider_than_pitch\\.toml: lifters: .*pitch"
    taller_than_radius taller_than_radius.toml "taller_than_radius\\.toml: lifters: .*height"
    ball_too_large ball_too_large.toml "ball_too_large\\.toml(:[0-9]+)?: (lifters|charge\\.sizes)"
    filling_08 filling_08.toml "filling_08\\.toml:[0-9]+: charge\\.filling: must be in \\(0, 0\\.6"
    missing_profile missing_profile.toml
    "missing_profile\\.toml:[0-9]+: lifters\\.profile: .*no_such_profile\\.csv.*does not exist"
    restitution_15 restitution_15.toml
    "restitution_15\\.toml:[0-9]+: interactions\\.0\\.restitution: must be in \\(0, 1"
    negative_friction negative_friction.toml
    "negative_friction\\.toml:[0-9]+: interactions\\.1\\.friction: must be >= 0")
list(LENGTH MW_BAD_GEOMETRY n_items)
math(EXPR last "${n_items} - 1")
foreach(i RANGE 0 ${last} 3)
  math(EXPR j "${i} + 1")
  math(EXPR k "${i} + 2")
  list(GET MW_BAD_GEOMETRY ${i} name)
  list(GET MW_BAD_GEOMETRY ${j} file)
  list(GET MW_BAD_GEOMETRY ${k} regex)
  add_test(NAME cases.bad.${name}
           COMMAND ${EXPECT} 2 "${regex}" -- $<TARGET_FILE:millwear> check ${DATA}/${file})
  list(APPEND MW_CASE_TESTS cases.bad.${name})
endforeach()
# `run` refuses the same input before running anything.
add_test(NAME cases.bad.run_filling_08
         COMMAND ${EXPECT} 2 "charge\\.filling" -- $<TARGET_FILE:millwear> run
                 ${DATA}/filling_08.toml -o ${CMAKE_CURRENT_BINARY_DIR}/never.h5)
# The base of the bad files is itself valid, so each bad file fails for its one change.
add_test(NAME cases.bad.base_is_valid
         COMMAND ${EXPECT} 0 "particles: 200$" -- $<TARGET_FILE:millwear> check ${DATA}/good.toml)
list(APPEND MW_CASE_TESTS cases.bad.run_filling_08 cases.bad.base_is_valid)

# ---- PETSc is a plug-in, loaded only by a profile update (docs/performance.md §5) ----------
# loads.sh traces the shared objects each process loads (LD_DEBUG=files).
set(LOADS ${CMAKE_CURRENT_SOURCE_DIR}/../support/loads.sh)
set(TINY_WEAR1 ${TINY_ESKOM} --set wear.steps=1)
add_test(NAME cases.plugin.run_without_wear_loads_no_petsc
         COMMAND ${LOADS} no "petsc|millwear_tao" "wrote" -- $<TARGET_FILE:millwear> run
                 ${CASES}/moys2001/mill60.toml -o ${CMAKE_CURRENT_BINARY_DIR}/moys60_noplugin.h5
                 ${TINY_MOYS})
add_test(NAME cases.plugin.run_without_wear_loads_no_petsc.np2
         COMMAND ${LOADS} no "petsc|millwear_tao" "wrote" -- ${MPI2} $<TARGET_FILE:millwear> run
                 ${CASES}/moys2001/mill60.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/moys60_noplugin_np2.h5 ${TINY_MOYS})
add_test(NAME cases.plugin.check_loads_no_petsc
         COMMAND ${LOADS} no "petsc|millwear_tao" "particles: 200$" -- $<TARGET_FILE:millwear>
                 check ${DATA}/good.toml)
add_test(NAME cases.plugin.wear_run_loads_it
         COMMAND ${LOADS} yes "libmillwear_tao" "wear step 1/1: W = " -- $<TARGET_FILE:millwear>
                 run ${CASES}/matimba/slice.toml -o ${CMAKE_CURRENT_BINARY_DIR}/matimba_plugin.h5
                 ${TINY_WEAR1})
# A missing plug-in stops a wear run before its first window, naming the file; one that is not
# a shared object stops it at the first profile update, naming the file and dlopen's reason.
add_test(NAME cases.plugin.missing
         COMMAND ${CMAKE_COMMAND} -E env
                 MILLWEAR_TAO_PLUGIN=${CMAKE_CURRENT_BINARY_DIR}/no_such_plugin.so
                 ${EXPECT} 1 "MILLWEAR_TAO_PLUGIN=.*no_such_plugin\\.so: no such file" --
                 $<TARGET_FILE:millwear> run ${CASES}/matimba/slice.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/matimba_missing.h5 ${TINY_WEAR1})
add_test(NAME cases.plugin.broken
         COMMAND ${CMAKE_COMMAND} -E env MILLWEAR_TAO_PLUGIN=${DATA}/good.toml
                 ${EXPECT} 1 "cannot load the PETSc/TAO plug-in .*good\\.toml: .*MILLWEAR_TAO_PLUGIN" --
                 $<TARGET_FILE:millwear> run ${CASES}/matimba/slice.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/matimba_broken.h5 ${TINY_WEAR1})
set_tests_properties(cases.plugin.run_without_wear_loads_no_petsc.np2 PROPERTIES PROCESSORS 2)
list(APPEND MW_CASE_TESTS cases.plugin.run_without_wear_loads_no_petsc
     cases.plugin.run_without_wear_loads_no_petsc.np2 cases.plugin.check_loads_no_petsc
     cases.plugin.wear_run_loads_it cases.plugin.missing cases.plugin.broken)

# ---- HDF5 without the S3 driver's network stack (cmake/MillwearHDF5.cmake) ------------------
# Linked static, a run (1 and 2 ranks) maps neither a shared HDF5 nor libcurl and its TLS and
# Kerberos libraries (about 5 MB of each rank's resident pages, docs/performance.md §5), and the
# program exports no HDF5 symbol: the shared HDF5 that PETSc's plug-in brings to a wear run
# (cases.plugin.wear_run_loads_it) binds to its own copy, not to the program's. Linked shared,
# the run maps the shared HDF5 the configuration says it uses.
if(MW_HDF5_LINKAGE STREQUAL "static")
  set(MW_H5_NET "libhdf5|libcurl|libgnutls|libssl|libcrypto|libkrb5|libssh2|libldap")
  add_test(NAME cases.hdf5.static_run_loads_no_network_libs
           COMMAND ${LOADS} no "${MW_H5_NET}" "wrote" -- $<TARGET_FILE:millwear> run
                   ${CASES}/moys2001/mill60.toml -o ${CMAKE_CURRENT_BINARY_DIR}/moys60_h5static.h5
                   ${TINY_MOYS})
  add_test(NAME cases.hdf5.static_run_loads_no_network_libs.np2
           COMMAND ${LOADS} no "${MW_H5_NET}" "wrote" -- ${MPI2} $<TARGET_FILE:millwear> run
                   ${CASES}/moys2001/mill60.toml -o
                   ${CMAKE_CURRENT_BINARY_DIR}/moys60_h5static_np2.h5 ${TINY_MOYS})
  add_test(NAME cases.hdf5.static_exports_no_hdf5_symbol
           COMMAND sh -c "nm -D --defined-only \"$0\" > nm.txt && [ -s nm.txt ] || { echo 'nm read no symbols'; exit 1; }; if grep -E ' H5[A-Za-z0-9_]*$' nm.txt; then echo 'exports HDF5 symbols'; exit 1; fi"
                   $<TARGET_FILE:millwear>)
  set_tests_properties(cases.hdf5.static_run_loads_no_network_libs.np2 PROPERTIES PROCESSORS 2)
  list(APPEND MW_CASE_TESTS cases.hdf5.static_run_loads_no_network_libs
       cases.hdf5.static_run_loads_no_network_libs.np2 cases.hdf5.static_exports_no_hdf5_symbol)
else()
  add_test(NAME cases.hdf5.shared_run_loads_libhdf5
           COMMAND ${LOADS} yes "libhdf5" "wrote" -- $<TARGET_FILE:millwear> run
                   ${CASES}/moys2001/mill60.toml -o ${CMAKE_CURRENT_BINARY_DIR}/moys60_h5shared.h5
                   ${TINY_MOYS})
  list(APPEND MW_CASE_TESTS cases.hdf5.shared_run_loads_libhdf5)
endif()

# ---- lifter operators, lifters.from, hold_filling from the command line (geometry.md §4b) ---
set(SHIM50 --set lifters.operators.0.type=shim --set lifters.operators.0.height=0.05)
add_test(NAME cases.operators.profile_shim
         COMMAND ${EXPECT} 0 "stage 1: lifters\\.operators\\.0: shim 0\\.05 m: .*tilt 6\\.193 deg" --
                 $<TARGET_FILE:millwear> profile ${CASES}/kendal/unworn.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/kendal_shim_stages ${SHIM50})
# the shim takes free volume: the held charge loses balls, and says how many
add_test(NAME cases.operators.hold_after_shim
         COMMAND ${EXPECT} 0 "the operators changed the lifters' volume by \\+0\\.0[0-9]+ m\\^3 and the charge by -[0-9]+ balls" --
                 $<TARGET_FILE:millwear> check ${CASES}/kendal/unworn.toml ${SHIM50})
add_test(NAME cases.operators.bar_too_high
         COMMAND ${EXPECT} 2 "unworn\\.toml: lifters\\.operators\\.0\\.height: the bar height must be in" --
                 $<TARGET_FILE:millwear> check ${CASES}/kendal/unworn.toml
                 --set lifters.operators.0.type=shim --set lifters.operators.0.height=0.5)
add_test(NAME cases.operators.raised_past_the_axis
         COMMAND ${EXPECT} 2 "unworn\\.toml: lifters\\.operators\\.1: the lifter is .* must be lower than R - d_max" --
                 $<TARGET_FILE:millwear> check ${CASES}/kendal/unworn.toml ${SHIM50}
                 --set lifters.operators.1.type=raise --set lifters.operators.1.height=2.2)
# a chained run: one tiny Lethabo wear step, then a run from the step after it, whose lifters
# start at the first run's service hours (the Eskom law's adaptive step: hundreds of hours)
add_test(NAME cases.chain.first
         COMMAND ${EXPECT} 0 "wear step 1/1: W = " -- $<TARGET_FILE:millwear> run
                 ${CASES}/lethabo/slice.toml -o ${CMAKE_CURRENT_BINARY_DIR}/lethabo_chain_first.h5
                 ${TINY_WEAR1})
add_test(NAME cases.chain.second
         COMMAND ${EXPECT} 0 "lifters from .*lethabo_chain_first\\.h5:last \\(/wear/step_001 of 1 steps, 43 x 2 nodes\\), starting age [1-9][0-9]*(\\.[0-9]+)? h" --
                 $<TARGET_FILE:millwear> run ${CASES}/lethabo/slice.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/lethabo_chain_second.h5 ${TINY_WEAR1}
                 --lifters-from ${CMAKE_CURRENT_BINARY_DIR}/lethabo_chain_first.h5:last)
set_tests_properties(cases.chain.first PROPERTIES FIXTURES_SETUP lethabo_chain)
set_tests_properties(cases.chain.second PROPERTIES FIXTURES_REQUIRED lethabo_chain)
list(APPEND MW_CASE_TESTS cases.operators.profile_shim cases.operators.hold_after_shim
     cases.operators.bar_too_high cases.operators.raised_past_the_axis cases.chain.first
     cases.chain.second)
# ---- the thesis' studies (docs/studies.md), shortened: 300 balls, windows of 0.03 rev, one wear
# step per life, on 2 ranks; study_check.py reads what the study table must show
set(MW_STUDY_TESTS)
foreach(study kendal matimba)
  if(study STREQUAL "kendal")
    set(short --set life:wear.steps=1 --set shimmed_life:wear.steps=1)
  else()
    set(short --set life:wear.steps=1)
  endif()
  add_test(NAME cases.study.${study}.plan
           COMMAND ${EXPECT} 0 "stage 5/5 " -- $<TARGET_FILE:millwear> study
                   ${CASES}/${study}/study.toml -o ${CMAKE_CURRENT_BINARY_DIR}/study_${study}
                   --plan)
  add_test(NAME cases.study.${study}.np2
           COMMAND ${EXPECT} 0 "study: wrote .*study_steps\\.png" -- ${MPI2}
                   $<TARGET_FILE:millwear> study ${CASES}/${study}/study.toml -o
                   ${CMAKE_CURRENT_BINARY_DIR}/study_${study} -q ${TINY_ESKOM} ${short})
  add_test(NAME cases.study.${study}.table
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study_check.py ${study}
                   ${CMAKE_CURRENT_BINARY_DIR}/study_${study})
  set_tests_properties(cases.study.${study}.np2 PROPERTIES PROCESSORS 2
                       FIXTURES_SETUP study_${study})
  set_tests_properties(cases.study.${study}.table PROPERTIES FIXTURES_REQUIRED study_${study})
  list(APPEND MW_STUDY_TESTS cases.study.${study}.plan cases.study.${study}.np2
       cases.study.${study}.table)
endforeach()
# pattern against total replacement (cases/lethabo/pattern_study.toml), shortened alike; the life
# runs the 7 steps whose step 6 the half-new life starts from, and that one 2 steps
add_test(NAME cases.study.pattern.np2
         COMMAND ${EXPECT} 0 "study: wrote .*study_steps\\.png" -- ${MPI2} $<TARGET_FILE:millwear>
                 study ${CASES}/lethabo/pattern_study.toml -o
                 ${CMAKE_CURRENT_BINARY_DIR}/study_pattern -q ${TINY_ESKOM} --set life:wear.steps=7
                 --set half_new_life:wear.steps=2)
add_test(NAME cases.study.pattern.table
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/study_check.py pattern
                 ${CMAKE_CURRENT_BINARY_DIR}/study_pattern)
set_tests_properties(cases.study.pattern.np2 PROPERTIES PROCESSORS 2 FIXTURES_SETUP study_pattern)
set_tests_properties(cases.study.pattern.table PROPERTIES FIXTURES_REQUIRED study_pattern)
list(APPEND MW_STUDY_TESTS cases.study.pattern.np2 cases.study.pattern.table)
list(APPEND MW_CASE_TESTS ${MW_STUDY_TESTS})
# ---- rank counts: one whole revolution of a small Moys mill on 1, 2 and 4 ranks -------------
# The physics is not bitwise the same on another rank count (the force sums change order and the
# flow amplifies the rounding, docs/parallel.md §7): what a revolution measures (power from the
# torque and from the dissipation, mean kinetic energy, centre of the position density) must
# agree with the 1-rank run's within the limits stated there (ranks_agree.py). The Moys mill at
# 60 % of critical with 300 balls of 12 mm (65,000 steps a revolution; its 6.7 mm balls take
# 157,000), 0.25 revolution to settle and 0.75 recorded.
set(RANKS_MOYS --set charge.count=300 --set charge.sizes.0.diameter=0.012
    --set run.settle_revolutions=0.25 --set run.record_revolutions=0.75)
set(MW_RANKS_TESTS)
foreach(np 1 2 4)
  add_test(NAME cases.ranks.moys60.np${np}
           COMMAND ${EXPECT} 0 "wrote" -- ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np}
                   ${MW_MPIEXEC_EXTRA_FLAGS} $<TARGET_FILE:millwear> run
                   ${CASES}/moys2001/mill60.toml -o
                   ${CMAKE_CURRENT_BINARY_DIR}/ranks_moys60_np${np}.h5 ${RANKS_MOYS})
  set_tests_properties(cases.ranks.moys60.np${np} PROPERTIES PROCESSORS ${np}
                       FIXTURES_SETUP ranks_moys60)
  list(APPEND MW_RANKS_TESTS cases.ranks.moys60.np${np})
endforeach()
add_test(NAME cases.ranks.moys60.agree
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/ranks_agree.py
                 ${CMAKE_CURRENT_BINARY_DIR}/ranks_moys60_np1.h5
                 ${CMAKE_CURRENT_BINARY_DIR}/ranks_moys60_np2.h5
                 ${CMAKE_CURRENT_BINARY_DIR}/ranks_moys60_np4.h5)
set_tests_properties(cases.ranks.moys60.agree PROPERTIES FIXTURES_REQUIRED ranks_moys60)
list(APPEND MW_CASE_TESTS ${MW_RANKS_TESTS} cases.ranks.moys60.agree)

set_tests_properties(${MW_CASE_TESTS} PROPERTIES LABELS "cases;cli" TIMEOUT 120)
set_tests_properties(${MW_RANKS_TESTS} PROPERTIES LABELS "cases;cli;ranks" TIMEOUT 900)
set_tests_properties(${MW_STUDY_TESTS} PROPERTIES LABELS "cases;cli;study" TIMEOUT 300)
