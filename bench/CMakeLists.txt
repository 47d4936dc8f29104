# Benchmark programs: they print figures (docs/performance.md) and never run as tests. Each links what
# it measures; the ones that start the testbed's programs depend on them.
# mrtb_bench(<name> LINK <target>... [DEPENDS <target>...]) -> bench_<name>.cpp as mrtb-bench-<name>.
function(mrtb_bench name)
  cmake_parse_arguments(B "" "" "LINK;DEPENDS" ${ARGN})
  add_executable(mrtb-bench_${name} bench_${name}.cpp)
  string(REPLACE "_" "-" pretty mrtb-bench-${name})
  set_target_properties(mrtb-bench_${name} PROPERTIES OUTPUT_NAME ${pretty})
  target_link_libraries(mrtb-bench_${name} PRIVATE ${B_LINK} mrtb_test_support)
  target_compile_definitions(mrtb-bench_${name} PRIVATE MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                                        MRTB_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  if(B_DEPENDS)
    add_dependencies(mrtb-bench_${name} ${B_DEPENDS})
  endif()
endfunction()

mrtb_bench(analysis LINK mrtb_analysis spdlog::spdlog)
mrtb_bench(campaign LINK mrtb_campaign mrtb_testbed)
mrtb_bench(inproc LINK mrtb_sim)
mrtb_bench(netem LINK mrtb_netem)
mrtb_bench(realtime LINK mrtb_testbed)
mrtb_bench(run_memory DEPENDS mrtb)
mrtb_bench(shm LINK mrtb_link)
mrtb_bench(testbed LINK mrtb_testbed)
target_sources(mrtb-bench_testbed PRIVATE bench_testbed_pingpong.cpp  # the raw DDS reference
                                          bench_testbed_condition.cpp)  # one measured condition, its row
# mrtb-bench-shm's own fixed-size types (shared memory needs them): bench_shm.idl -> bench_shm.{c,h}.
idlc_generate(TARGET mrtb_bench_shm_idl FILES ${CMAKE_CURRENT_SOURCE_DIR}/bench_shm.idl DEFAULT_EXTENSIBILITY final)
target_sources(mrtb-bench_shm PRIVATE bench_shm_roles.cpp)  # the child processes
target_link_libraries(mrtb-bench_shm PRIVATE mrtb_bench_shm_idl)
