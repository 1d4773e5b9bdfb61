# millwear's version (project()) and the git commit of the source tree, for --version and the
# provenance of every result file. The header is written at configure time and refreshed by every
# build (target mw_version_header), rewritten only when the commit or its dirty state changed.
set(MW_VERSION_HEADER ${PROJECT_BINARY_DIR}/generated/millwear/version.hpp)
set(MW_VERSION_SCRIPT ${CMAKE_CURRENT_LIST_DIR}/MillwearVersionHeader.cmake)
set(MW_VERSION_ARGS -DSRC=${PROJECT_SOURCE_DIR} -DOUT=${MW_VERSION_HEADER}
    -DVERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${MW_VERSION_ARGS} -P ${MW_VERSION_SCRIPT})
add_custom_target(mw_version_header
  COMMAND ${CMAKE_COMMAND} ${MW_VERSION_ARGS} -P ${MW_VERSION_SCRIPT}
  BYPRODUCTS ${MW_VERSION_HEADER}
  COMMENT "millwear version header (git commit)" VERBATIM)
add_library(mw_version INTERFACE)
target_include_directories(mw_version INTERFACE ${PROJECT_BINARY_DIR}/generated)
add_dependencies(mw_version mw_version_header)
add_library(mw::version ALIAS mw_version)
