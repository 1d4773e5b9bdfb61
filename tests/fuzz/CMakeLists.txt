# libFuzzer targets (configure with -DMW_BUILD_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
# -DCMAKE_C_COMPILER=clang); see docs/case-reference.md, "Fuzzing the loader".
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MW_BUILD_FUZZ=ON needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
add_executable(fuzz_case ${CMAKE_CURRENT_LIST_DIR}/fuzz_case.cpp)
target_link_libraries(fuzz_case PRIVATE mw::io)
mw_warnings(fuzz_case)
target_compile_options(fuzz_case PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_case PRIVATE -fsanitize=fuzzer,address,undefined)
target_compile_definitions(fuzz_case PRIVATE
  MW_IO_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/io/data")

# the lifter profile and height-table CSV loaders (liner/lifter_grid.hpp); lifter_grid.cpp is
# compiled into the target so that libFuzzer sees its coverage and ASan/UBSan check it
add_executable(fuzz_profile ${CMAKE_CURRENT_LIST_DIR}/fuzz_profile.cpp
               ${PROJECT_SOURCE_DIR}/src/liner/lifter_grid.cpp)
target_link_libraries(fuzz_profile PRIVATE mw::core fmt::fmt)
mw_warnings(fuzz_profile)
target_compile_options(fuzz_profile PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_options(fuzz_profile PRIVATE -fsanitize=fuzzer,address,undefined)
