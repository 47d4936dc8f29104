# Python allocators through the PYTHON plugin (label python; the DDS ones also integration).
mrtb_test_executable(test_python_allocator LINK mrtb_testbed mrtb_campaign SOURCES test_python_allocator.cpp
                     DEPENDS mrtb mrtb-world mrtb-agent mrtb_python_allocator mrtb_test_greedy)
target_compile_definitions(test_python_allocator PRIVATE GREEDY_PLUGIN="$<TARGET_FILE:mrtb_test_greedy>")
gtest_discover_tests(test_python_allocator DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "python" TIMEOUT 600)
