# Test programs. Tests find the fixtures (data/reference, configs/scenarios) through MRTB_SOURCE_DIR
# and the programs they run through MRTB_BIN_DIR; tests/support holds header-only helpers
# (#include "support/test_util.hpp").
include(GoogleTest)

add_library(mrtb_test_support INTERFACE)
target_include_directories(mrtb_test_support INTERFACE ${CMAKE_SOURCE_DIR}/tests)

# mrtb_test_executable(<exe> (MODULE <target> | LINK <target>...) SOURCES <file>... [DEPENDS <target>...])
#   A GoogleTest program. MODULE: a module's own test, linking that module alone; it takes the module's
#   layer, so the layering check stops it from linking anything above. LINK: a system test (tests/),
#   linking what it drives. DEPENDS: the programs it runs, built before it.
function(mrtb_test_executable exe)
  cmake_parse_arguments(T "" "MODULE" "LINK;SOURCES;DEPENDS" ${ARGN})
  add_executable(${exe} ${T_SOURCES})
  target_link_libraries(${exe} PRIVATE ${T_MODULE} ${T_LINK} mrtb_test_support GTest::gtest GTest::gmock
                                       GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                            MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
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
