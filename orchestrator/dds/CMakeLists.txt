# The DDS transport of `mrtb run`: launches / watches / tears down mrtb-world and mrtb-agent processes.
add_library(mrtb_dds_orchestrator STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/runner.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/cli.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/launcher.cpp)
target_include_directories(mrtb_dds_orchestrator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_dds_orchestrator PUBLIC mrtb_orchestrator mrtb_dds_world mrtb_dds CLI11::CLI11)
# Building the tool (or anything linking the runner) builds the processes it starts.
add_dependencies(mrtb_dds_orchestrator mrtb-world mrtb-agent)
