# Test programs. Tests find the fixtures (data/reference, configs/scenarios) through MRTB_SOURCE_DIR
# and the programs they run through MRTB_BIN_DIR; tests/support holds header-only helpers
# (#include "support/test_util.hpp").
include(GoogleTest)

add_library(mrtb_test_support INTERFACE)
target_include_directories(mrtb_test_support INTERFACE ${CMAKE_SOURCE_DIR}/tests)

# Test programs compile once what nearly all of them include: GoogleTest, yaml-cpp (through the
# description headers) and the standard headers the tests use most, as one precompiled header that
# every test program reuses (parsing them was about half of a test file's compile time). The tests' own
# code needs no more than -Og: what they test is the modules' libraries, compiled with the build type's
# flags, and at -O3 code generation was the other half. (-O1 is not used: GCC 12 gives false
# -Warray-bounds errors for std::string there; for the same kind of reason the libraries get no
# precompiled header: at -O3 GCC 12 reports -Wstringop-overflow inside std::string when it comes from one.)
# With ccache, set its sloppiness to pch_defines,time_macros (or configure with -DMRTB_TEST_PCH=OFF),
# else ccache does not cache the test files' compiles.
option(MRTB_TEST_PCH "Precompile the headers the test programs share" ON)
set(MRTB_TEST_OPT "$<$<CONFIG:Release,RelWithDebInfo>:-Og>")
if(MRTB_TEST_PCH)
  file(WRITE ${CMAKE_BINARY_DIR}/generated/mrtb_test_pch.cpp "// the test programs' precompiled header\n")
  add_library(mrtb_test_pch STATIC ${CMAKE_BINARY_DIR}/generated/mrtb_test_pch.cpp)
  target_link_libraries(mrtb_test_pch PRIVATE GTest::gtest GTest::gmock yaml-cpp)
  target_compile_options(mrtb_test_pch PRIVATE ${MRTB_TEST_OPT})
  target_compile_definitions(mrtb_test_pch PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                   MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  target_precompile_headers(mrtb_test_pch PRIVATE
    <gtest/gtest.h> <gmock/gmock.h> <yaml-cpp/yaml.h>
    <algorithm> <atomic> <chrono> <cmath> <cstdint> <cstdio> <cstdlib> <filesystem> <fstream> <functional>
    <map> <memory> <optional> <random> <set> <sstream> <string> <thread> <vector>)
endif()

# Every test program removes the scratch folders it made when all its tests passed (compiled once).
add_library(mrtb_test_scratch_cleanup OBJECT ${CMAKE_SOURCE_DIR}/tests/support/scratch_cleanup.cpp)
target_link_libraries(mrtb_test_scratch_cleanup PRIVATE mrtb_test_support GTest::gtest)
target_compile_options(mrtb_test_scratch_cleanup PRIVATE ${MRTB_TEST_OPT})

# mrtb_test_executable(<exe> (MODULE <target> | LINK <target>...) SOURCES <file>... [DEPENDS <target>...])
#   A GoogleTest program. MODULE: a module's own test, linking that module alone; it takes the module's
#   layer, so the layering check stops it from linking anything above. LINK: a system test (tests/),
#   linking what it drives. DEPENDS: the programs it runs, built before it.
function(mrtb_test_executable exe)
  cmake_parse_arguments(T "" "MODULE" "LINK;SOURCES;DEPENDS" ${ARGN})
  add_executable(${exe} ${T_SOURCES} $<TARGET_OBJECTS:mrtb_test_scratch_cleanup>)
  target_link_libraries(${exe} PRIVATE ${T_MODULE} ${T_LINK} mrtb_test_support GTest::gtest GTest::gmock
                                       GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                            MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  target_compile_options(${exe} PRIVATE ${MRTB_TEST_OPT})
  if(MRTB_TEST_PCH)
    target_precompile_headers(${exe} REUSE_FROM mrtb_test_pch)
  endif()
  if(T_MODULE)
    get_target_property(layer ${T_MODULE} MRTB_LAYER)
    mrtb_layer(${exe} ${layer} PEERS ${T_MODULE})
  endif()
  if(T_DEPENDS)
    add_dependencies(${exe} ${T_DEPENDS})
  endif()
endfunction()

# mrtb_gtest(<exe> <label> <same arguments as mrtb_test_executable> [TIMEOUT <s>])
#   A test program whose every test case is a ctest test with the label <label>.
function(mrtb_gtest exe label)
  cmake_parse_arguments(G "" "TIMEOUT" "" ${ARGN})
  mrtb_test_executable(${exe} ${G_UNPARSED_ARGUMENTS})
  set(props LABELS ${label})
  if(G_TIMEOUT)
    list(APPEND props TIMEOUT ${G_TIMEOUT})
  endif()
  gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES ${props})
endfunction()
