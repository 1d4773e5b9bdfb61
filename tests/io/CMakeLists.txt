# tests of module io: case files
mw_add_test(NAME test_io_case
  SOURCES test_case_load.cpp test_case_errors.cpp test_case_corpus.cpp test_vocabulary.cpp
  LIBS mw::io
  RANKS 1 2
  LABELS io
  TIMEOUT 60)
target_compile_definitions(test_io_case PRIVATE MW_IO_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_include_directories(test_io_case PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)

mw_add_test(NAME test_io_case_dump SOURCES test_case_dump.cpp
  LIBS mw::io tomlplusplus::tomlplusplus LABELS io TIMEOUT 60)
target_compile_definitions(test_io_case_dump PRIVATE
  MW_IO_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  MW_CASES_DIR="${PROJECT_SOURCE_DIR}/cases"
  MW_SIM_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/sim/data")

# libFuzzer target for the case loader (clang only): cmake -DMW_BUILD_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
if(MW_BUILD_FUZZ)
  add_subdirectory(../fuzz ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
endif()

# ---- the `millwear` command: subcommands, check's report, scale refusal, init templates -----
set(EXPECT ${PROJECT_SOURCE_DIR}/tests/support/expect.sh)
set(MOYS50 ${PROJECT_SOURCE_DIR}/cases/moys2001/mill50.toml)
set(IO_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)
set(MW_CLI_TESTS)
# a function, not a macro: a macro would evaluate the regex's backslashes once more
function(mw_cli_test name rc regex)
  add_test(NAME cli.${name} COMMAND ${EXPECT} ${rc} "${regex}" -- $<TARGET_FILE:millwear> ${ARGN})
  set(MW_CLI_TESTS ${MW_CLI_TESTS} cli.${name} PARENT_SCOPE)
endfunction()
# a mistyped subcommand: the nearest, exit 2
mw_cli_test(subcommand_suggestion 2 "unknown subcommand \"chek\"; did you mean \"check\"" chek
            ${MOYS50})
mw_cli_test(subcommand_list 2 "the subcommands are: .*check.*init" zzzz)
# what the case builds (issue: mill, lifters, charge, contact, wear plan, time with ranks)
mw_cli_test(check_mill 0
            "speed: 28\\.69 rpm = 50 % of critical .*D_c = D - d_max = 0\\.5433 m" check ${MOYS50})
mw_cli_test(check_lifters 0
            "wear cells: 22 around x 1 along = 22 per lifter; 1 mm to 1 mm along s \\(uniform\\)"
            check ${MOYS50})
mw_cli_test(check_graded_cells 0 "0\\.112 mm to 1\\.565 mm along s \\(cosine-graded\\)" check
            ${MOYS50} --set lifters.cell_spacing=graded)
# mixed lifters: each kind's lifters and stages in check's notes (docs/geometry.md §4c)
mw_cli_test(check_mixed_lifters 0
            "lifter kind 1 \\(8 lifters: 1, 2, 4, 5, 7, 8, 10, 11\\).*raise 0\\.003 m: max height 0\\.025 m"
            check ${IO_DATA}/mixed_lifters.toml)
mw_cli_test(check_charge 0 "size class 0: d = 6\\.7 mm, 4164 balls, 5\\.115 kg" check ${MOYS50})
mw_cli_test(check_contact 0 "overlap 3\\.01e-08 m .* under its own weight, 4\\.58e-05 m .* at the impact speed omega R = 0\\.826 m/s"
            check ${MOYS50})
mw_cli_test(check_time 0 "estimated run time: .* s\\) on 1 rank\\(s\\), every window and wear step, likely .* to .*"
            check ${MOYS50})
mw_cli_test(check_wear_plan 0 "wear: 12 steps .*a_abrasion = 0\\.1; wear law .Eskom lifter steel. .*adaptive steps of at most 7 mm at any node"
            check ${PROJECT_SOURCE_DIR}/cases/lethabo/full3d.toml --set charge.count=300)
mw_cli_test(check_wear_plan_calibrated 0 "wear: 8 steps .*a_abrasion = 0\\.1; W calibrated .*0\\.385"
            check ${MOYS50} --set wear.steps=8 --set wear.a_impact=1.0 --set wear.a_abrasion=0.1
            --set wear.target_area_fraction=0.385)
mw_cli_test(check_by_mass 0 "size class 1: d = 3\\.35 mm, 9992 balls, 1\\.53[34] kg \\(50 % of the mass"
            check ${MOYS50} --set charge.count=11241 --set charge.sizes.0.fraction=0.5
            --set charge.sizes.1.diameter=0.00335 --set charge.sizes.1.fraction=0.5)
mw_cli_test(check_units_warning 0
            "warning: lifters\\.profile: the lifters are 0\\.022 mm high .*are the units right"
            check ${IO_DATA}/moys_60.toml --set lifters.profile=square22_m_as_mm.csv)
# Scale before allocation: the Moys mill 10 times longer with 0.2 mm balls is 1.6e9 balls (the
# issue's 1.6e8 and more: no machine holds them); refused with the key and the machine's memory
# before any ball is placed (it died in std::bad_alloc and MPI_Abort), by check and by run.
set(HUGE --set charge.sizes.0.diameter=0.0002 --set mill.length=0.23)
mw_cli_test(check_refuses_what_cannot_fit 2
            "mill50\\.toml: charge\\.filling: 15[0-9]{8} balls \\(charge\\.filling = 0\\.2, smallest balls charge\\.sizes\\.0\\.diameter = 0\\.0002 m\\) need about [0-9.]+ (GiB|TiB) .*more than the .* \\((MemTotal|cgroup|ulimit)"
            check ${MOYS50} ${HUGE})
mw_cli_test(run_refuses_what_cannot_fit 2 "charge\\.filling: 15[0-9]{8} balls .*more than the"
            run ${MOYS50} -o ${CMAKE_CURRENT_BINARY_DIR}/never_huge.h5 ${HUGE})
# `millwear wear` writes what lifters.profile reads, and reads what a case gives
add_test(NAME cli.wear_output_is_a_profile
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_wear_profile.sh $<TARGET_FILE:millwear>
                 ${CMAKE_CURRENT_BINARY_DIR}/wear_profile ${IO_DATA}/moys_60.toml)
list(APPEND MW_CLI_TESTS cli.wear_output_is_a_profile)
# every template of `millwear init` loads, checks cleanly and runs
add_test(NAME cli.init_templates
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_init.sh $<TARGET_FILE:millwear>
                 ${CMAKE_CURRENT_BINARY_DIR}/init_templates)
list(APPEND MW_CLI_TESTS cli.init_templates)
set_tests_properties(${MW_CLI_TESTS} PROPERTIES LABELS "io;cli" TIMEOUT 120)

# ---- `millwear study` (docs/studies.md) --------------------------------------------------------
# two chained tiny wear stages on 2 ranks: bit-for-bit chaining, the tables, skip and rerun
add_test(NAME cli.study_chain_restart
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_study.sh ${MPIEXEC_EXECUTABLE}
                 ${MPIEXEC_NUMPROC_FLAG} 2 ${MW_MPIEXEC_EXTRA_FLAGS} -- $<TARGET_FILE:millwear>
                 ${CMAKE_CURRENT_BINARY_DIR}/study_chain ${IO_DATA}/study_chain.toml)
set_tests_properties(cli.study_chain_restart PROPERTIES LABELS "io;cli" TIMEOUT 300 PROCESSORS 2)
# bad study files: exit 2 naming the study file and the key, before any stage runs
set(MW_STUDY_BAD
    bad_key "study_bad_key\\.toml:6: study\\.stage\\.0\\.sett: unknown key \\(did you mean \"set\"\\?\\)"
    bad_case "study_bad_case\\.toml:5: study\\.stage\\.0\\.case: file \".*no_such_case\\.toml\" does not exist"
    bad_from "study_bad_from\\.toml:6: study\\.stage\\.0\\.lifters_from: \"b\" names no earlier stage"
    bad_dup "study_bad_dup\\.toml:7: study\\.stage\\.1\\.name: \"a\" is the name of study\\.stage\\.0 too"
    bad_set "study_bad_set\\.toml: study\\.stage\\.0: stage \"a\": .*charge\\.countt")
list(LENGTH MW_STUDY_BAD n_bad)
math(EXPR last_bad "${n_bad} - 1")
foreach(i RANGE 0 ${last_bad} 2)
  math(EXPR j "${i} + 1")
  list(GET MW_STUDY_BAD ${i} name)
  list(GET MW_STUDY_BAD ${j} regex)
  mw_cli_test(study_${name} 2 "${regex}" study ${IO_DATA}/study_${name}.toml -o
              ${CMAKE_CURRENT_BINARY_DIR}/study_${name})
  set_tests_properties(cli.study_${name} PROPERTIES LABELS "io;cli" TIMEOUT 60)
endforeach()
# a --set of a stage the study does not have
mw_cli_test(study_bad_stage_set 2 "--set: nosuch:run\\.record_revolutions=1: \"nosuch\" is no stage"
            study ${IO_DATA}/study_chain.toml -o ${CMAKE_CURRENT_BINARY_DIR}/study_never
            --set nosuch:run.record_revolutions=1)
# the sweep: two speeds x two fillings are four stages, each with its overrides (--plan runs none)
mw_cli_test(study_sweep_plan 0
            "stage 4/4 mill_fraction_critical0\\.7_filling0\\.3: moys_60\\.toml --set mill\\.speed\\.fraction_critical=0\\.7 --set charge\\.filling=0\\.3"
            study ${IO_DATA}/study_sweep.toml -o ${CMAKE_CURRENT_BINARY_DIR}/study_sweep --plan)
set_tests_properties(cli.study_bad_stage_set cli.study_sweep_plan PROPERTIES LABELS "io;cli"
                     TIMEOUT 60)
