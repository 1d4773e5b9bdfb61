# optimise: S^2 objectives (plain C++) and their PETSc/TAO solution. PETSc only in tao_solve.cpp,
# which is built into the plug-in libmillwear_tao.so (a MODULE with its own copy of the objective
# code); mw::optimise itself is PETSc-free and loads the plug-in on the first need
# (tao_loader.cpp), so programs that never solve never map PETSc (docs/performance.md §5).
include(GNUInstallDirs)
set(MW_TAO_PLUGIN_RELDIR ${CMAKE_INSTALL_LIBDIR}/millwear)

add_library(millwear_tao MODULE tao_solve.cpp objective.cpp)
set_target_properties(millwear_tao PROPERTIES
  OUTPUT_NAME millwear_tao
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(millwear_tao PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(millwear_tao PRIVATE mw::core MPI::MPI_CXX PkgConfig::PETSC fmt::fmt)
# Every symbol resolved at link time (no surprise at dlopen); only the entry point is exported.
target_link_options(millwear_tao PRIVATE -Wl,--no-undefined)
mw_warnings(millwear_tao)
install(TARGETS millwear_tao LIBRARY DESTINATION ${MW_TAO_PLUGIN_RELDIR})

mw_module(NAME optimise
  SOURCES objective.cpp tao_loader.cpp
  PUBLIC mw::core MPI::MPI_CXX
  PRIVATE fmt::fmt ${CMAKE_DL_LIBS})
# Where the loader looks (after MILLWEAR_TAO_PLUGIN and the executable's folder): the installed
# layout relative to the executable, the build tree, the configured install prefix.
target_compile_definitions(mw_optimise PRIVATE
  MW_TAO_PLUGIN_NAME="$<TARGET_FILE_NAME:millwear_tao>"
  MW_TAO_PLUGIN_RELDIR="${MW_TAO_PLUGIN_RELDIR}"
  MW_TAO_PLUGIN_BUILD="$<TARGET_FILE:millwear_tao>"
  MW_TAO_PLUGIN_INSTALL="${CMAKE_INSTALL_FULL_LIBDIR}/millwear/$<TARGET_FILE_NAME:millwear_tao>")
# Whatever links mw::optimise can solve: building it builds the plug-in.
add_dependencies(mw_optimise millwear_tao)
