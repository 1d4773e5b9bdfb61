# Benchmarks (Google Benchmark and driver scripts). Each module keeps its own folder.
find_package(benchmark REQUIRED)
foreach(sub engine wear output)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()
