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

# The plot tool (tools/millwear_plot.py) on synthetic files written with h5py.
add_test(NAME output_plot_tool
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_plot.py
                 ${PROJECT_SOURCE_DIR}/tools/millwear_plot.py ${CMAKE_CURRENT_BINARY_DIR}/plot_test
         WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(output_plot_tool PROPERTIES LABELS output TIMEOUT 120)

# ParaView itself opening the XDMF files, where ParaView is installed (not a build dependency).
find_program(MW_PVPYTHON pvpython)
if(MW_PVPYTHON)
  add_test(NAME output_xdmf_paraview
           COMMAND ${MW_PVPYTHON} --force-offscreen-rendering
                   ${CMAKE_CURRENT_SOURCE_DIR}/check_xdmf_paraview.py xdmf_case.xdmf 50 4 3
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(output_xdmf_paraview PROPERTIES FIXTURES_REQUIRED output_xdmf_file
                       LABELS output TIMEOUT 120)
endif()
