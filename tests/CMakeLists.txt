# One GoogleTest executable per folder; every *.cpp in the folder belongs to it.
# Tests find the fixtures (data/reference, configs/scenarios) through MRTB_SOURCE_DIR.
function(mrtb_test_folder folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*.cpp)
  if(NOT srcs)
    return()
  endif()
  set(exe test_${folder}_old)
  add_executable(${exe} ${srcs})
  target_link_libraries(${exe} PRIVATE mrtb_all mrtb_test_support GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${exe} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  gtest_discover_tests(${exe} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${folder})
endfunction()

add_library(mrtb_all INTERFACE)
target_link_libraries(mrtb_all INTERFACE mrtb_orchestrator mrtb_analysis mrtb_testbed mrtb_campaign)

foreach(folder netem orchestrator analysis campaign faults observe safety)
  mrtb_test_folder(${folder})
endforeach()

add_subdirectory(integration)
add_subdirectory(cluster)
add_subdirectory(plugin)

# Benchmarks: programs that print figures (never run as tests).
file(GLOB bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_*.cpp)
foreach(src ${bench_srcs})
  get_filename_component(name ${src} NAME_WE)
  add_executable(mrtb-${name} ${src})
  string(REPLACE "_" "-" pretty mrtb-${name})
  set_target_properties(mrtb-${name} PROPERTIES OUTPUT_NAME ${pretty})
  target_link_libraries(mrtb-${name} PRIVATE mrtb_all mrtb_test_support)
  target_compile_definitions(mrtb-${name} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}" MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
endforeach()
# mrtb-bench-shm's own fixed-size types (shared memory needs them): bench_shm.idl -> bench_shm.{c,h}.
idlc_generate(TARGET mrtb_bench_shm_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/bench/bench_shm.idl DEFAULT_EXTENSIBILITY final)
target_link_libraries(mrtb-bench_shm PRIVATE mrtb_bench_shm_idl mrtb_idl)

# The whole stored study (10,800 trials, ~15 s): `ctest -L oracle_full`.
add_test(NAME oracle_full_10800 COMMAND mrtb oracle --show 5)
set_tests_properties(oracle_full_10800 PROPERTIES LABELS "oracle_full" TIMEOUT 900
                     PASS_REGULAR_EXPRESSION "total: 10800/10800 trials match")

# Testbed processes on three emulated hosts (network namespaces, veth, bridge; 10 % loss on one host in
# the second case, that host behind a 1 Mbit/s link in the third; in the fourth a real sshd on one host
# and its agents started by the ssh launcher): `ctest -L netns`.
# Needs root and iproute2 (skipped otherwise); removes everything it made.
foreach(case plain netem slowlink ssh)
  add_test(NAME netns_${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/netns/netns_test.sh $<TARGET_FILE:mrtb>
                                      ${CMAKE_SOURCE_DIR} ${case})
  set_tests_properties(netns_${case} PROPERTIES LABELS netns TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endforeach()
