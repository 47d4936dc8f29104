# Allocator plugins: the example plugin built in-tree, plugins for every error class, and the tests
# (label plugin; the DDS ones also integration). test_plugin_install (label install) installs mrtb into a
# temporary prefix, builds examples/allocator-plugin against it with find_package(mrtb) and runs its tests.
add_library(mrtb_test_greedy MODULE ${CMAKE_SOURCE_DIR}/examples/allocator-plugin/src/greedy_claim.cpp)
target_link_libraries(mrtb_test_greedy PRIVATE mrtb_allocator_plugin)
set_target_properties(mrtb_test_greedy PROPERTIES CXX_VISIBILITY_PRESET hidden)
foreach(p bad_abi no_symbol throwing crashing variant)
  add_library(mrtb_test_${p} MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plugins/${p}.cpp)
  target_link_libraries(mrtb_test_${p} PRIVATE mrtb_allocator_plugin)
  set_target_properties(mrtb_test_${p} PROPERTIES CXX_VISIBILITY_PRESET hidden)
endforeach()
# The second build of variant.cpp: one comparison differs (<= for <).
add_library(mrtb_test_variant_le MODULE ${CMAKE_CURRENT_SOURCE_DIR}/plugins/variant.cpp)
target_link_libraries(mrtb_test_variant_le PRIVATE mrtb_allocator_plugin)
target_compile_definitions(mrtb_test_variant_le PRIVATE MRTB_TEST_VARIANT_LE)
set_target_properties(mrtb_test_variant_le PROPERTIES CXX_VISIBILITY_PRESET hidden)

mrtb_test_executable(test_plugin LINK mrtb_testbed mrtb_campaign SOURCES test_plugin.cpp
                     DEPENDS mrtb mrtb-world mrtb-agent mrtb_test_greedy mrtb_test_bad_abi mrtb_test_no_symbol
                             mrtb_test_throwing mrtb_test_crashing mrtb_test_variant mrtb_test_variant_le)
target_compile_definitions(test_plugin PRIVATE
  GREEDY_PLUGIN="$<TARGET_FILE:mrtb_test_greedy>" BAD_ABI_PLUGIN="$<TARGET_FILE:mrtb_test_bad_abi>"
  NO_SYMBOL_PLUGIN="$<TARGET_FILE:mrtb_test_no_symbol>" THROWING_PLUGIN="$<TARGET_FILE:mrtb_test_throwing>"
  CRASHING_PLUGIN="$<TARGET_FILE:mrtb_test_crashing>" VARIANT_LT_PLUGIN="$<TARGET_FILE:mrtb_test_variant>"
  VARIANT_LE_PLUGIN="$<TARGET_FILE:mrtb_test_variant_le>")
gtest_discover_tests(test_plugin DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "plugin" TIMEOUT 600)

add_test(NAME plugin_install_example
         COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DBUILD=${CMAKE_BINARY_DIR}
                 -DWORK=${CMAKE_BINARY_DIR}/plugin-install-test -DGENERATOR=${CMAKE_GENERATOR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_example.cmake)
set_tests_properties(plugin_install_example PROPERTIES LABELS "plugin;install;integration" TIMEOUT 1500)
