# Layer 5: the DDS transport of `mrtb run`: launches / watches / tears down mrtb-world and mrtb-agent
# processes.

# The DDS runner by role: runner.cpp (the runner), run_files.cpp (the trial description it writes for
# the processes, the session key), supervision.cpp (spawn / reap / wait /
# teardown), session.cpp (process sessions), domain_lease.cpp (DDS domain ids), launcher.cpp (where a
# process runs: local, netns, ssh), zygote.cpp (the client of mrtb-zygote), cli.cpp (`mrtb dds-ps`);
# internal.hpp joins them.
add_library(mrtb_testbed STATIC src/runner.cpp src/run_files.cpp src/supervision.cpp src/session.cpp src/domain_lease.cpp
                                src/launcher.cpp src/cli.cpp src/zygote.cpp)
target_include_directories(mrtb_testbed PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_testbed PUBLIC mrtb_orchestrator mrtb_world mrtb_link CLI11::CLI11
                                   PRIVATE mrtb_zygote_proto)
mrtb_layer(mrtb_testbed 5 PEERS mrtb_orchestrator)
# Building the tool (or anything linking the runner) builds the processes it starts.
add_dependencies(mrtb_testbed mrtb-world mrtb-agent mrtb-zygote)

add_subdirectory(test)
