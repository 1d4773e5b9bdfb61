# tests of module output
mw_add_test(NAME output_h5file SOURCES test_h5file.cpp LIBS mw::output RANKS 1 2 4
            LABELS output TIMEOUT 60)

# Crash safety: a helper program that writes slowly, killed with SIGKILL by the test.
add_executable(output_slow_writer slow_writer.cpp)
target_link_libraries(output_slow_writer PRIVATE mw::output)
mw_warnings(output_slow_writer)
mw_add_test(NAME output_crash SOURCES test_crash.cpp LIBS mw::output RANKS 1 LABELS output
            TIMEOUT 60)
target_compile_definitions(output_crash PRIVATE MW_SLOW_WRITER="$<TARGET_FILE:output_slow_writer>")
add_dependencies(output_crash output_slow_writer)

mw_add_test(NAME output_xdmf SOURCES test_xdmf.cpp LIBS mw::output RANKS 2 LABELS output
            TIMEOUT 60)
set_tests_properties(output_xdmf.np2 PROPERTIES FIXTURES_SETUP output_xdmf_file)
add_test(NAME output_xdmf_check
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf.py xdmf_case.xdmf=balls,lifters
                 xdmf_case_trajectory.xdmf=frame_0,frame_2
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(output_xdmf_check PROPERTIES FIXTURES_REQUIRED output_xdmf_file
                     LABELS output TIMEOUT 60)

# Short runs of real cases for the result-reading tools (plot, report, export): a wear run
# (Matimba slice: 300 balls, 2 wear steps of 0.01 + 0.02 revolution) and a Moys run whose
# 0.02-revolution record is far shorter than a revolution per lifter (pooled toe and shoulder).
set(MW_SHORT_RUNS ${CMAKE_CURRENT_BINARY_DIR}/short_runs)
add_test(NAME output_short_runs
         COMMAND sh -c "mkdir -p \"$1\" && \"$0\" run \"$2/matimba/slice.toml\" -o \"$1/matimba.h5\" --set charge.count=300 --set run.settle_revolutions=0.01 --set run.record_revolutions=0.02 --set wear.steps=2 -q && \"$0\" run \"$2/moys2001/mill60.toml\" -o \"$1/moys60.h5\" --set charge.count=300 --set run.settle_revolutions=0.01 --set run.record_revolutions=0.02 -q"
                 $<TARGET_FILE:millwear> ${MW_SHORT_RUNS} ${PROJECT_SOURCE_DIR}/cases)
set_tests_properties(output_short_runs PROPERTIES FIXTURES_SETUP output_short_runs
                     LABELS output TIMEOUT 300)

# The plot tool (tools/millwear_plot.py) on synthetic files written with h5py and on the short
# runs: every picture each calls for, each panel with data.
set(MW_ALL_PICTURES pdp.png,lifter_forces.png,cell_energy.png,spectra.png,profiles.png,timeseries.png)
add_test(NAME output_plot_tool
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot.py
                 ${PROJECT_SOURCE_DIR}/tools/millwear_plot.py ${CMAKE_CURRENT_BINARY_DIR}/plot_test
                 ${MW_SHORT_RUNS}/matimba.h5=${MW_ALL_PICTURES}
                 ${MW_SHORT_RUNS}/moys60.h5=pdp.png,lifter_forces.png,cell_energy.png,spectra.png,timeseries.png
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(output_plot_tool PROPERTIES FIXTURES_REQUIRED output_short_runs
                     LABELS output TIMEOUT 300)

# ParaView itself opening the XDMF files, where ParaView is installed (not a build dependency).
find_program(MW_PVPYTHON pvpython)
if(MW_PVPYTHON)
  add_test(NAME output_xdmf_paraview
           COMMAND ${MW_PVPYTHON} --force-offscreen-rendering
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf_paraview.py xdmf_case.xdmf 50 4 3
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(output_xdmf_paraview PROPERTIES FIXTURES_REQUIRED output_xdmf_file
                       LABELS output TIMEOUT 120)
  # the XDMF of a real run: lifters coloured by the impact energy per m^2 when opened
  add_test(NAME output_xdmf_paraview_run
           COMMAND ${MW_PVPYTHON} --force-offscreen-rendering
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf_paraview.py ${MW_SHORT_RUNS}/matimba.xdmf
                   auto auto
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(output_xdmf_paraview_run PROPERTIES FIXTURES_REQUIRED output_short_runs
                       LABELS output TIMEOUT 300)
  # the worn lifter series of the wear run (2 steps: 3 profiles), scrubbed frame by frame
  add_test(NAME output_xdmf_paraview_wear
           COMMAND ${MW_PVPYTHON} --force-offscreen-rendering
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf_paraview.py --wear
                   ${MW_SHORT_RUNS}/matimba.wear.xdmf 3
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(output_xdmf_paraview_wear PROPERTIES FIXTURES_REQUIRED output_short_runs
                       LABELS output TIMEOUT 300)
endif()
# the XDMF of a real run against its HDF5 file (a real XML parser, every DataItem resolved)
add_test(NAME output_xdmf_check_run
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf.py
                 ${MW_SHORT_RUNS}/matimba.xdmf=balls,lifters ${MW_SHORT_RUNS}/moys60.xdmf=balls,lifters
                 ${MW_SHORT_RUNS}/matimba.wear.xdmf=step_000,step_001,step_002
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(output_xdmf_check_run PROPERTIES FIXTURES_REQUIRED output_short_runs
                     LABELS output TIMEOUT 60)

# What a user reads from a run: end-of-run summary, /provenance (and a resume chain on 2 ranks),
# `millwear report`, `millwear export`, bad input, the h5py example of docs/output.md.
add_test(NAME output_result_tools
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_result_tools.py
                 $<TARGET_FILE:millwear> ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR}
                 ${MW_SHORT_RUNS} ${CMAKE_CURRENT_BINARY_DIR}/result_tools
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(output_result_tools PROPERTIES FIXTURES_REQUIRED output_short_runs
                     LABELS output PROCESSORS 2 TIMEOUT 600)
