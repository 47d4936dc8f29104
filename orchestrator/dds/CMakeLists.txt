# The DDS transport of `mrtb run`: launches / watches / tears down mrtb-world and mrtb-agent processes.
# The trial files the testbed's processes start from (config.yaml + trial.yaml; they know RunConfig),
# for the runner and for mrtb-world / mrtb-agent.
add_library(mrtb_dds_run_files STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/run_files.cpp)
target_include_directories(mrtb_dds_run_files PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_dds_run_files PUBLIC mrtb_orchestrator mrtb_dds)

# The DDS runner by role: runner.cpp (the runner, its files), supervision.cpp (spawn / reap / wait /
# teardown), session.cpp (process sessions), domain_lease.cpp (DDS domain ids), launcher.cpp (where a
# process runs: local, netns, ssh); internal.hpp joins them.
add_library(mrtb_dds_orchestrator STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/runner.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/supervision.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/session.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/domain_lease.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/launcher.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/cli.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/zygote.cpp)
target_include_directories(mrtb_dds_orchestrator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_dds_orchestrator PUBLIC mrtb_orchestrator mrtb_dds_run_files mrtb_dds_world mrtb_dds CLI11::CLI11)
# mrtb-zygote: mrtb-agent's and mrtb-world's code loaded once, forking ready-loaded children on request
# (zygote.cpp / zygote_main.cpp). Bound now, so its children find every symbol already resolved.
add_executable(mrtb-zygote ${CMAKE_CURRENT_SOURCE_DIR}/src/zygote_main.cpp)
target_link_libraries(mrtb-zygote PRIVATE mrtb_dds_agent_main mrtb_dds_world_main)
target_link_options(mrtb-zygote PRIVATE -Wl,-z,now)
# Building the tool (or anything linking the runner) builds the processes it starts.
add_dependencies(mrtb_dds_orchestrator mrtb-world mrtb-agent mrtb-zygote)
