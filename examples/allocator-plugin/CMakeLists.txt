# An allocator plugin built out of tree against an installed mrtb:
#   cmake -S examples/allocator-plugin -B build-plugin -DCMAKE_PREFIX_PATH=/path/to/mrtb/prefix
#   cmake --build build-plugin && ctest --test-dir build-plugin
cmake_minimum_required(VERSION 3.25)
project(mrtb_greedy_allocator VERSION 1.0.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(mrtb 0.2 REQUIRED)

# The plugin: a shared module exporting mrtb_allocator_plugin_entry. It needs only the header-only
# plugin interface (mrtb::allocator_plugin), no mrtb library.
add_library(greedy_claim MODULE src/greedy_claim.cpp)
target_link_libraries(greedy_claim PRIVATE mrtb::allocator_plugin)
set_target_properties(greedy_claim PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden)
install(TARGETS greedy_claim LIBRARY DESTINATION lib/mrtb/plugins)

enable_testing()
# Unit tests: the plugin under the real robot shell and trial engine (mrtb::sim), in this process.
add_executable(test_greedy tests/test_greedy.cpp)
target_link_libraries(test_greedy PRIVATE mrtb::sim)
target_compile_definitions(test_greedy PRIVATE GREEDY_PLUGIN="$<TARGET_FILE:greedy_claim>")
add_dependencies(test_greedy greedy_claim)
add_test(NAME greedy_unit COMMAND test_greedy)

# End to end with the installed mrtb: in-process and over DDS give byte-identical tables; bad params are
# a one-line error with exit status 2.
add_test(NAME greedy_inproc_equals_dds
         COMMAND ${CMAKE_COMMAND} -DMRTB=${mrtb_EXECUTABLE} -DPLUGIN=$<TARGET_FILE:greedy_claim>
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/e2e -P ${CMAKE_CURRENT_SOURCE_DIR}/tests/inproc_equals_dds.cmake)
set_tests_properties(greedy_inproc_equals_dds PROPERTIES TIMEOUT 600)
