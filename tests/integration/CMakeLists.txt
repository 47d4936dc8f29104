# DDS testbed tests. test_dds_unit: serialisation / conversion round trips (label unit).
# test_dds_classes: dds::World and dds::Agent in one process over loopback DDS (label unit).
# test_integration: DDS runs against the in-process runner, crash / hang teardown (label integration).
# test_zygote: processes forked by mrtb-zygote, their supervision and the fork+exec fallback.
# test_smoke: `mrtb run configs/smoke-2robots.yaml` with two robot processes (labels smoke, integration).
foreach(t dds_unit dds_classes integration smoke realtime zygote)
  add_executable(test_${t} ${CMAKE_CURRENT_SOURCE_DIR}/test_${t}.cpp)
  target_link_libraries(test_${t} PRIVATE mrtb_dds_orchestrator GTest::gtest GTest::gtest_main)
  target_compile_definitions(test_${t} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
endforeach()
add_dependencies(test_smoke mrtb)
add_dependencies(test_realtime mrtb mrtb-world mrtb-agent)
gtest_discover_tests(test_dds_unit DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
gtest_discover_tests(test_dds_classes DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit TIMEOUT 120)
gtest_discover_tests(test_integration DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 120)
# test_zygote: processes forked by mrtb-zygote (supervision, kill -9 cases, fallback; label integration).
gtest_discover_tests(test_zygote DISCOVERY_TIMEOUT 60 PROPERTIES LABELS integration TIMEOUT 180)
add_dependencies(test_zygote mrtb)
# one ctest test (several labels; gtest_discover_tests flattens a label list)
add_test(NAME dds_smoke COMMAND test_smoke)
set_tests_properties(dds_smoke PROPERTIES LABELS "smoke;integration" TIMEOUT 120)
# Real time (docs/testbed.md "Real time"): label realtime; the two-robot run also smoke.
gtest_discover_tests(test_realtime DISCOVERY_TIMEOUT 60 TEST_FILTER "-RealtimeSmoke.*" PROPERTIES LABELS realtime TIMEOUT 600)
add_test(NAME realtime_smoke COMMAND test_realtime --gtest_filter=RealtimeSmoke.*)
set_tests_properties(realtime_smoke PROPERTIES LABELS "realtime;smoke" TIMEOUT 300)
# The DDS domain lease directory as `mrtb run` meets it: planted links, foreign or open directories
# refused (exit 2, the path named, nothing touched); as root also in /tmp, in a private mount namespace.
add_test(NAME lease_dir COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lease_dir_test.sh $<TARGET_FILE:mrtb> ${CMAKE_SOURCE_DIR})
set_tests_properties(lease_dir PROPERTIES LABELS integration TIMEOUT 300)
