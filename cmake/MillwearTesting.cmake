# mw_add_test(NAME <name> SOURCES <files...> [RANKS 1 2 4] [LABELS <labels...>] [LIBS <targets...>]
#             [TIMEOUT <s>])
# One executable per test group, linked with the shared MPI-aware Catch2 main. With RANKS, one
# ctest entry per rank count (<name>.np<N>) runs the same binary through mpiexec: each test's
# checks must hold on every rank count listed (bitwise only where a test compares bitwise; the
# physics on another rank count agrees statistically, docs/parallel.md §7).
function(mw_add_test)
  cmake_parse_arguments(T "" "NAME;TIMEOUT" "SOURCES;RANKS;LABELS;LIBS" ${ARGN})
  if(NOT T_RANKS)
    set(T_RANKS 1)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE mw_test_main ${T_LIBS})
  mw_warnings(${T_NAME})
  foreach(np IN LISTS T_RANKS)
    add_test(NAME ${T_NAME}.np${np}
             COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MW_MPIEXEC_EXTRA_FLAGS}
                     ${MPIEXEC_PREFLAGS} $<TARGET_FILE:${T_NAME}> ${MPIEXEC_POSTFLAGS})
    set_tests_properties(${T_NAME}.np${np} PROPERTIES
      PROCESSORS ${np} LABELS "${T_LABELS};np${np}" TIMEOUT ${T_TIMEOUT}
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endforeach()
endfunction()
