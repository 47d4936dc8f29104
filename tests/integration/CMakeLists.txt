# DDS testbed system tests, against the in-process runner.
# test_dds_classes: dds::World and dds::Agent in one process over loopback DDS, on a domain of the
# runner's leases (label unit).
# test_integration: DDS runs against the in-process runner, crash / hang teardown (failure), sessions,
# loss and the event log (session) (label integration).
# test_zygote: processes forked by mrtb-zygote, their supervision and the fork+exec fallback.
# test_smoke: `mrtb run configs/smoke-2robots.yaml` with two robot processes (labels smoke, integration).
mrtb_gtest(test_dds_classes unit LINK mrtb_agent mrtb_world mrtb_testbed SOURCES test_dds_classes.cpp TIMEOUT 120)
mrtb_gtest(test_integration integration LINK mrtb_testbed
           SOURCES test_integration_failure.cpp test_integration_session.cpp
           DEPENDS mrtb-world mrtb-agent mrtb-zygote TIMEOUT 120)
mrtb_gtest(test_zygote integration LINK mrtb_testbed SOURCES test_zygote.cpp DEPENDS mrtb mrtb-zygote TIMEOUT 180)
# one ctest test (several labels; gtest_discover_tests flattens a label list)
mrtb_test_executable(test_smoke LINK mrtb_testbed SOURCES test_smoke.cpp DEPENDS mrtb)
add_test(NAME dds_smoke COMMAND test_smoke)
set_tests_properties(dds_smoke PROPERTIES LABELS "smoke;integration" TIMEOUT 120)
# Real time (docs/testbed.md "Real time"): label realtime; the two-robot run also smoke.
if(MRTB_SOAK_TESTS)
  mrtb_test_executable(test_realtime LINK mrtb_testbed SOURCES test_realtime.cpp test_realtime_verdict.cpp DEPENDS mrtb mrtb-world mrtb-agent)
  gtest_discover_tests(test_realtime DISCOVERY_TIMEOUT 60 TEST_FILTER "-RealtimeSmoke.*" PROPERTIES LABELS realtime TIMEOUT 600)
  add_test(NAME realtime_smoke COMMAND test_realtime --gtest_filter=RealtimeSmoke.*)
  set_tests_properties(realtime_smoke PROPERTIES LABELS "realtime;smoke" TIMEOUT 300)
endif()
# The DDS domain lease directory as `mrtb run` meets it: planted links, foreign or open directories
# refused (exit 2, the path named, nothing touched); as root also in /tmp, in a private mount namespace.
add_test(NAME lease_dir COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/lease_dir_test.sh $<TARGET_FILE:mrtb> ${CMAKE_SOURCE_DIR})
set_tests_properties(lease_dir PROPERTIES LABELS integration TIMEOUT 300)
