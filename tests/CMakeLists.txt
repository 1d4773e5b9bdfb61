add_library(mw_test_main OBJECT support/mpi_main.cpp)
target_link_libraries(mw_test_main PUBLIC Catch2::Catch2 MPI::MPI_CXX)
target_include_directories(mw_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/support)
# Where test data and the shared validation folder live, for tests that read files.
target_compile_definitions(mw_test_main PUBLIC
  MW_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MW_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")

add_subdirectory(geometry)
add_subdirectory(neighbor)
add_subdirectory(contact)
add_subdirectory(integrate)
add_subdirectory(liner)
add_subdirectory(charge)
add_subdirectory(wear)
add_subdirectory(optimise)
add_subdirectory(parallel)
add_subdirectory(io)
add_subdirectory(output)
add_subdirectory(sim)
