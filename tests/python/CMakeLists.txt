# Python allocators through the PYTHON plugin (label python; the DDS ones also integration).
mrtb_test_executable(test_python_allocator LINK mrtb_testbed mrtb_campaign SOURCES test_python_allocator.cpp
                     DEPENDS mrtb mrtb-world mrtb-agent mrtb_python_allocator mrtb_test_greedy)
target_compile_definitions(test_python_allocator PRIVATE GREEDY_PLUGIN="$<TARGET_FILE:mrtb_test_greedy>")
gtest_discover_tests(test_python_allocator DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "python" TIMEOUT 600)

# The Python package `mrtb`, with the interpreter the plugin embeds (pytest, pandas: Debian packages).
add_test(NAME python_package COMMAND ${MRTB_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/test_mrtb_package.py)
set_tests_properties(python_package PROPERTIES LABELS "python;integration" TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;MRTB_SOURCE_DIR=${CMAKE_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")
