# io: the TOML case file (schema, validation, --set overrides). toml++ stays private to this module.
if(NOT MW_BUILD_FUZZ)
  mw_module(NAME io
    SOURCES case.cpp
    PUBLIC mw::core
    PRIVATE tomlplusplus::tomlplusplus fmt::fmt)
else()
  # Fuzzing build (tests/fuzz): the loader and toml++ (compiled header-only into it) are
  # instrumented for libFuzzer's coverage and checked by ASan/UBSan.
  mw_module(NAME io
    SOURCES case.cpp
    PUBLIC mw::core
    PRIVATE fmt::fmt)
  target_compile_definitions(mw_io PRIVATE TOML_HEADER_ONLY=1)
  target_compile_options(mw_io PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(mw_io INTERFACE -fsanitize=address,undefined)
endif()
