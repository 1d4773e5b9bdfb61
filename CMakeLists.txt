cmake_minimum_required(VERSION 3.25)
project(millwear VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

# ---- Options: every millwear cache setting is here (the summary at the end prints them). ----
option(MW_BUILD_TESTS "Build the Catch2 test suite" ON)
option(MW_BUILD_BENCH "Build the benchmark programs in bench/ (needs Google Benchmark)" ON)
option(MW_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(MW_HDF5_STATIC "Link HDF5's static archive (without the S3 driver's libcurl) where it links" ON)
# mpiexec flags for tests and benchmarks. As root, Open MPI needs --allow-run-as-root; more ranks
# than cores need --oversubscribe.
option(MW_ALLOW_RUN_AS_ROOT "Pass --allow-run-as-root to mpiexec in tests" ON)
set(MW_MPIEXEC_EXTRA_FLAGS "--oversubscribe" CACHE STRING "Extra mpiexec flags for tests (list)")
# PETSC_DIR and PETSC_ARCH (where PETSc is, when pkg-config does not find it): cmake/MillwearPETSc.cmake.
if(MW_ALLOW_RUN_AS_ROOT)
  list(APPEND MW_MPIEXEC_EXTRA_FLAGS --allow-run-as-root)   # the tests' flags (a normal variable)
endif()

# ---- Dependencies ----
set(MPI_CXX_SKIP_MPICXX ON CACHE BOOL "No deprecated MPI-2 C++ bindings")
find_package(MPI REQUIRED COMPONENTS C CXX)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(tomlplusplus REQUIRED)
find_package(fmt REQUIRED)
find_package(CLI11 QUIET CONFIG)
if(NOT CLI11_FOUND)
  find_path(CLI11_INCLUDE_DIR CLI/CLI.hpp REQUIRED)
  add_library(CLI11::CLI11 INTERFACE IMPORTED)
  target_include_directories(CLI11::CLI11 INTERFACE ${CLI11_INCLUDE_DIR})
endif()
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "millwear needs the parallel (MPI) build of HDF5: apt-get install libhdf5-openmpi-dev")
endif()
include(MillwearHDF5)
include(MillwearPETSc)
find_package(CGAL 5.5 REQUIRED)
if(MW_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
endif()

include(MillwearTargets)
include(MillwearVersion)

# ---- Modules (their dependency graph: docs/architecture.md) ----
add_subdirectory(src/core)
add_subdirectory(src/particles)
add_subdirectory(src/geometry)
add_subdirectory(src/neighbor)
add_subdirectory(src/contact)
add_subdirectory(src/integrate)
add_subdirectory(src/liner)
add_subdirectory(src/charge)
add_subdirectory(src/wear)
add_subdirectory(src/optimise)
add_subdirectory(src/parallel)
add_subdirectory(src/io)
add_subdirectory(src/output)
add_subdirectory(src/sim)
add_subdirectory(src/apps)

if(MW_BUILD_TESTS)
  enable_testing()
  include(MillwearTesting)
  add_subdirectory(tests)
endif()
if(MW_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# ---- clang-format check: `cmake --build build --target format-check` (scripts/test.sh runs it) ----
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_custom_target(format-check
    COMMAND ${CMAKE_COMMAND} -DCLANG_FORMAT=${CLANG_FORMAT} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/FormatCheck.cmake
    COMMENT "clang-format --dry-run --Werror on src include tests bench")
else()
  add_custom_target(format-check
    COMMAND ${CMAKE_COMMAND} -E echo "format-check: clang-format not found (apt-get install clang-format)"
    COMMAND ${CMAKE_COMMAND} -E false)
endif()

# ---- Summary ----
include(FeatureSummary)
add_feature_info(MW_BUILD_TESTS MW_BUILD_TESTS "the Catch2 test suite (ctest)")
add_feature_info(MW_BUILD_BENCH MW_BUILD_BENCH "the benchmark programs of bench/")
add_feature_info(MW_BUILD_FUZZ MW_BUILD_FUZZ "libFuzzer targets of the case and profile readers")
add_feature_info(MW_HDF5_STATIC MW_HDF5_STATIC "link HDF5's static archive where it links without libcurl")
add_feature_info(format-check CLANG_FORMAT "the clang-format check, target format-check")
feature_summary(WHAT ENABLED_FEATURES DISABLED_FEATURES
                DESCRIPTION "millwear ${PROJECT_VERSION} configuration:" QUIET_ON_EMPTY)
string(REPLACE ";" " " _mw_flags "${MW_MPIEXEC_EXTRA_FLAGS}")
message(STATUS "millwear: build type ${CMAKE_BUILD_TYPE}, ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
message(STATUS "millwear: MPI ${MPI_CXX_VERSION} (${MPIEXEC_EXECUTABLE}); tests add: ${_mw_flags}")
message(STATUS "millwear: HDF5 ${HDF5_VERSION} (parallel), linked ${MW_HDF5_LINKAGE}")
message(STATUS "millwear: PETSc ${PETSC_VERSION} (${PETSC_PREFIX}), only in the plug-in libmillwear_tao.so")
message(STATUS "millwear: CGAL ${CGAL_VERSION}, Eigen ${Eigen3_VERSION}, fmt ${fmt_VERSION}, toml++ ${tomlplusplus_VERSION}")
