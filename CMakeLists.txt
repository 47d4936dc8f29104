cmake_minimum_required(VERSION 3.25)
project(mrtb VERSION 0.2.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
add_compile_options(-Wall -Wextra)
# GCC 12 reports -Wrestrict for `"literal" + std::string` at -O2 (a false positive, GCC bug 105329).
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_GREATER_EQUAL 12
   AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  add_compile_options(-Wno-restrict)
endif()
option(MRTB_WERROR "Treat compiler warnings as errors (CI)" OFF)
# What a build holds besides the programs and the unit/integration tests: the benchmark programs, and
# the long system tests (fault soaks, real time, the Slurm cluster, network namespaces, the docs'
# commands, the whole oracle). The sanitizer build (CMakePresets.json asan-ubsan) leaves both out.
option(MRTB_BENCHMARKS "Build the benchmark programs (bench/)" ON)
option(MRTB_SOAK_TESTS "Add the long system tests (labels faults, realtime, cluster, netns, docs, oracle_full)" ON)
if(MRTB_WERROR)
  add_compile_options(-Werror)
endif()
# Sanitizers for the whole build, e.g. -DMRTB_SANITIZE="address;undefined" (CMakePresets.json: asan-ubsan).
set(MRTB_SANITIZE "" CACHE STRING "Sanitizers to build with (address, undefined, thread)")
if(MRTB_SANITIZE)
  list(JOIN MRTB_SANITIZE "," _mrtb_san)
  add_compile_options(-fsanitize=${_mrtb_san} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  # GCC's instrumentation makes -Wmaybe-uninitialized misfire inside libstdc++ (std::regex, std::function);
  # GCC's manual warns of exactly this for -fsanitize builds.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(-fsanitize=${_mrtb_san})
endif()


find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Curses REQUIRED)  # the terminal view (Debian libncurses-dev)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(GTest REQUIRED)
find_package(CycloneDDS REQUIRED)

# The git commit recorded with every run is read at build time (not configure time).
set(MRTB_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
add_custom_target(mrtb_git_version ALL
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${MRTB_GENERATED_DIR}/mrtb_git.h
          -P ${CMAKE_SOURCE_DIR}/cmake/git_version.cmake
  BYPRODUCTS ${MRTB_GENERATED_DIR}/mrtb_git.h
  COMMENT "Recording the git commit")

enable_testing()
include(cmake/layers.cmake)
include(cmake/testing.cmake)

add_subdirectory(core)
add_subdirectory(netem)
add_subdirectory(robot)
add_subdirectory(sim)
add_subdirectory(python)
add_subdirectory(idl)
add_subdirectory(description)
add_subdirectory(link)
add_subdirectory(agents)
add_subdirectory(world)
add_subdirectory(zygote)
add_subdirectory(orchestrator)
add_subdirectory(tests)
if(MRTB_BENCHMARKS)
  add_subdirectory(bench)
endif()
include(cmake/install.cmake)
mrtb_check_layers()
