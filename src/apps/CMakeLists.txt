# The Python that `millwear plot | report | export` run their tools with unless the user names one
# (--python, MILLWEAR_PYTHON): the first of python3 on PATH and /usr/bin/python3 that imports
# numpy, h5py and matplotlib here (the program searches again at run time if it is gone).
set(MW_PYTHON "" CACHE FILEPATH "Python for the result tools (empty: search)")
if(NOT MW_PYTHON)
  find_program(MW_PATH_PYTHON3 python3)
  foreach(py ${MW_PATH_PYTHON3} /usr/bin/python3)
    execute_process(COMMAND ${py} -c "import numpy, h5py, matplotlib" RESULT_VARIABLE rc
                    OUTPUT_QUIET ERROR_QUIET)
    if(rc EQUAL 0)
      set(MW_FOUND_PYTHON ${py})
      break()
    endif()
  endforeach()
else()
  set(MW_FOUND_PYTHON ${MW_PYTHON})
endif()
add_executable(millwear main.cpp profile_solver.cpp python_tools.cpp)
target_link_libraries(millwear PRIVATE mw::sim mw::io mw::optimise mw::wear_tool mw::surrogate mw::version
                      CLI11::CLI11 fmt::fmt)
target_compile_definitions(millwear PRIVATE MW_TOOLS_DIR="${PROJECT_SOURCE_DIR}/tools"
                           MW_PYTHON="${MW_FOUND_PYTHON}")
mw_warnings(millwear)
# the profile-update plug-in (PETSc/TAO, loaded at run time: docs/wear.md §3) is built with the
# program, so that `--target millwear` gives a millwear that can run a wear step
add_dependencies(millwear millwear_tao)
install(TARGETS millwear RUNTIME DESTINATION bin)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/millwear_plot.py
                 ${PROJECT_SOURCE_DIR}/tools/millwear_report.py
                 ${PROJECT_SOURCE_DIR}/tools/millwear_export.py
                 ${PROJECT_SOURCE_DIR}/tools/study_plot.py
                 ${PROJECT_SOURCE_DIR}/tools/axial_wear.py DESTINATION share/millwear)
