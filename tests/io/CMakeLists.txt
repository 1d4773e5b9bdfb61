# tests of module io: case files
mw_add_test(NAME test_io_case
  SOURCES test_case_load.cpp test_case_errors.cpp test_case_corpus.cpp
  LIBS mw::io
  RANKS 1 2
  LABELS io
  TIMEOUT 60)
target_compile_definitions(test_io_case PRIVATE MW_IO_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_include_directories(test_io_case PRIVATE ${PROJECT_SOURCE_DIR}/tests/fuzz)

# libFuzzer target for the case loader (clang only): cmake -DMW_BUILD_FUZZ=ON -DCMAKE_CXX_COMPILER=clang++
if(MW_BUILD_FUZZ)
  add_subdirectory(../fuzz ${CMAKE_CURRENT_BINARY_DIR}/fuzz)
endif()
