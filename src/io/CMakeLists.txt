# io: the TOML case file (schema, validation, --set overrides) and the case templates of
# `millwear init`. toml++ stays private to this module.
# The templates are compiled in from src/io/templates/*.toml and the Lethabo lifter profile
# (mesh/lethabo/unworn.csv): templates_text.cpp is generated at configure time, and again when
# they change.
set(MW_TEMPLATE_ENTRIES "")
foreach(t lab slice mill)
  set(f ${CMAKE_CURRENT_SOURCE_DIR}/templates/${t}.toml)
  file(READ ${f} text)
  string(APPEND MW_TEMPLATE_ENTRIES "    {\"${t}\", R\"mw_template(${text})mw_template\"},\n")
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
endforeach()
set(MW_LIFTER_CSV ${PROJECT_SOURCE_DIR}/mesh/lethabo/unworn.csv)
file(READ ${MW_LIFTER_CSV} MW_TEMPLATE_LIFTER)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MW_LIFTER_CSV}
             ${CMAKE_CURRENT_SOURCE_DIR}/templates/templates.cpp.in)
configure_file(templates/templates.cpp.in ${CMAKE_CURRENT_BINARY_DIR}/templates_text.cpp @ONLY)
if(NOT MW_BUILD_FUZZ)
  mw_module(NAME io
    SOURCES case.cpp case_dump.cpp templates.cpp ${CMAKE_CURRENT_BINARY_DIR}/templates_text.cpp
    PUBLIC mw::core
    PRIVATE tomlplusplus::tomlplusplus fmt::fmt mw::charge)
else()
  # Fuzzing build (tests/fuzz): the loader and toml++ (compiled header-only into it) are
  # instrumented for libFuzzer's coverage and checked by ASan/UBSan.
  mw_module(NAME io
    SOURCES case.cpp case_dump.cpp templates.cpp ${CMAKE_CURRENT_BINARY_DIR}/templates_text.cpp
    PUBLIC mw::core
    PRIVATE fmt::fmt mw::charge)
  target_compile_definitions(mw_io PRIVATE TOML_HEADER_ONLY=1)
  target_compile_options(mw_io PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(mw_io INTERFACE -fsanitize=address,undefined)
endif()
