# mw_module(NAME <name> [SOURCES <files...>] [PUBLIC <targets...>] [PRIVATE <targets...>])
# One library target per module, mw_<name> with the alias mw::<name>. A module without sources is
# an INTERFACE (header-only) target. Warnings are on for every module.
set(MW_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast
                -Wcast-align -Woverloaded-virtual -Wnull-dereference)

function(mw_warnings target)
  target_compile_options(${target} PRIVATE ${MW_WARNINGS})
endfunction()

function(mw_module)
  cmake_parse_arguments(M "" "NAME" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  if(M_SOURCES)
    add_library(mw_${M_NAME} STATIC ${M_SOURCES})
    target_include_directories(mw_${M_NAME} PUBLIC ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(mw_${M_NAME} PUBLIC ${M_PUBLIC} PRIVATE ${M_PRIVATE})
    mw_warnings(mw_${M_NAME})
  else()
    add_library(mw_${M_NAME} INTERFACE)
    target_include_directories(mw_${M_NAME} INTERFACE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(mw_${M_NAME} INTERFACE ${M_PUBLIC})
  endif()
  add_library(mw::${M_NAME} ALIAS mw_${M_NAME})
endfunction()
