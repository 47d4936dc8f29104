# cmake -DMRTB=<mrtb> -DPLUGIN=<libgreedy_claim.so> -DWORK=<dir> -P inproc_equals_dds.cmake
# The GREEDY plugin run by the installed mrtb in-process and over DDS (1 world + 4 agent processes, each
# agent dlopen()ing the plugin): the five tables are byte-identical; config_used.yaml carries the
# resolved params; bad params are a one-line error with exit status 2 before anything runs.
foreach(v MRTB PLUGIN WORK)
  if(NOT ${v})
    message(FATAL_ERROR "${v} is not set")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK}")
file(MAKE_DIRECTORY "${WORK}")

function(run_ok)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run_ok(${MRTB} scenarios generate --grid 19 --robots 4 --targets 10 --count 4 --seed 3 --out ${WORK}/scenarios.csv)

function(write_config path params)
  file(WRITE "${path}" "mission: {grid_size: 19, robots: 4, scenario_file: scenarios.csv}
allocator:
  name: plugin
  plugin: ${PLUGIN}
  params: ${params}
channel: {model: bernoulli, p: 0.25}
testbed: {wall_clock_limit_s: 120, teardown_grace_s: 1}
")
endfunction()

write_config(${WORK}/greedy.yaml "{claim_timeout_s: 30}")
run_ok(${MRTB} run ${WORK}/greedy.yaml --transport inproc --out ${WORK}/inproc --quiet)
run_ok(${MRTB} run ${WORK}/greedy.yaml --transport dds --out ${WORK}/dds --quiet)
foreach(t trial_summary system_performance robot_performance target_performance link_performance)
  execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files ${WORK}/inproc/${t}.csv ${WORK}/dds/${t}.csv RESULT_VARIABLE diff)
  if(NOT diff EQUAL 0)
    message(FATAL_ERROR "${t}.csv differs between in-process and DDS")
  endif()
endforeach()
file(READ ${WORK}/inproc/trial_summary.csv summary)
if(NOT summary MATCHES "GREEDY")
  message(FATAL_ERROR "trial_summary.csv has no GREEDY rows")
endif()
file(READ ${WORK}/dds/config_used.yaml used)
if(NOT used MATCHES "claim_timeout_s: 30" OR NOT used MATCHES "tie_break: lower_cell" OR NOT used MATCHES "protect_claims: false")
  message(FATAL_ERROR "config_used.yaml lacks the resolved params:\n${used}")
endif()

# Bad params: exit status 2, one line naming the key, no run folder.
write_config(${WORK}/bad.yaml "{tie_break: coin}")
execute_process(COMMAND ${MRTB} run ${WORK}/bad.yaml --transport dds --out ${WORK}/bad RESULT_VARIABLE rc
                OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "allocator.params" OR NOT err MATCHES "tie_break" OR EXISTS ${WORK}/bad)
  message(FATAL_ERROR "bad params: expected exit 2 naming allocator.params and tie_break, got ${rc}: ${err}")
endif()
string(STRIP "${err}" err1)
if(err1 MATCHES "\n")
  message(FATAL_ERROR "bad params: the error is not one line: ${err}")
endif()
message(STATUS "GREEDY: in-process == DDS, params written back, bad params rejected")
