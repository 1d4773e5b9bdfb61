add_executable(millwear main.cpp)
target_link_libraries(millwear PRIVATE mw::sim mw::io CLI11::CLI11)
target_compile_definitions(millwear PRIVATE
  MW_PLOT_SCRIPT="${PROJECT_SOURCE_DIR}/tools/millwear_plot.py")
mw_warnings(millwear)
install(TARGETS millwear RUNTIME DESTINATION bin)
install(PROGRAMS ${PROJECT_SOURCE_DIR}/tools/millwear_plot.py DESTINATION share/millwear OPTIONAL)
