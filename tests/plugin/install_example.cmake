# cmake -DSRC=<mrtb source> -DBUILD=<mrtb build> -DWORK=<dir> -DGENERATOR=<gen> -P install_example.cmake
# Installs mrtb into WORK/prefix (cmake --install), checks what was installed, builds
# examples/allocator-plugin out of tree against it (find_package(mrtb)) and runs the example's tests:
# its unit tests, and the installed mrtb running it in-process and over DDS with identical tables.
foreach(v SRC BUILD WORK GENERATOR)
  if(NOT ${v})
    message(FATAL_ERROR "${v} is not set")
  endif()
endforeach()
file(REMOVE_RECURSE "${WORK}")
set(prefix "${WORK}/prefix")

function(run_ok)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
endfunction()

run_ok(${CMAKE_COMMAND} --install ${BUILD} --prefix ${prefix})
foreach(f bin/mrtb bin/mrtb-world bin/mrtb-agent bin/mrtb-zygote include/mrtb/plugin/allocator_plugin.h
          include/mrtb/plugin/allocator_plugin.hpp include/mrtb/core/scenario.hpp include/mrtb/netem/channel.hpp
          include/mrtb/robot/allocator.hpp include/mrtb/sim/trial.hpp lib/libmrtb_core.a lib/libmrtb_netem.a
          lib/libmrtb_robot.a lib/libmrtb_sim.a lib/cmake/mrtb/mrtbConfig.cmake lib/cmake/mrtb/mrtbConfigVersion.cmake
          lib/cmake/mrtb/mrtbTargets.cmake lib/mrtb/plugins)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${prefix}/${f}")
  endif()
endforeach()

set(launcher)
find_program(CCACHE ccache)
if(CCACHE)
  set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${CCACHE})
endif()
run_ok(${CMAKE_COMMAND} -S ${SRC}/examples/allocator-plugin -B ${WORK}/build -G ${GENERATOR}
       -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_INSTALL_PREFIX=${prefix} ${launcher})
run_ok(${CMAKE_COMMAND} --build ${WORK}/build)
execute_process(COMMAND ${CMAKE_CTEST_COMMAND} --test-dir ${WORK}/build --output-on-failure --timeout 600
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
message("${out}")
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "the example's tests failed:\n${err}")
endif()
# The example installs its plugin into the default plugin folder, where a bare name finds it.
run_ok(${CMAKE_COMMAND} --install ${WORK}/build)
if(NOT EXISTS ${prefix}/lib/mrtb/plugins/libgreedy_claim.so)
  message(FATAL_ERROR "the example did not install into lib/mrtb/plugins")
endif()
file(WRITE ${WORK}/bare.yaml "mission: {grid_size: 19, robots: 4, scenario_file: build/e2e/scenarios.csv, num_trials: 1}
allocator: {name: plugin, plugin: greedy_claim}
")
run_ok(${prefix}/bin/mrtb run ${WORK}/bare.yaml --transport inproc --out ${WORK}/bare-run --quiet)
file(REMOVE_RECURSE "${WORK}")
message(STATUS "installed mrtb, built and tested examples/allocator-plugin against it")
