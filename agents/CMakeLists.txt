# Layer 4: the robot agent process. mrtb_agent is dds::Agent, the DDS adapter around one RobotShell and
# the netem shim; mrtb_agent_main is the process's main (agent_main), for mrtb-agent and for
# mrtb-zygote's children.
add_library(mrtb_agent STATIC src/agent.cpp src/agent_realtime.cpp)
target_include_directories(mrtb_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_agent PUBLIC mrtb_link)
mrtb_layer(mrtb_agent 4)

add_library(mrtb_agent_main STATIC src/agent_main.cpp)
target_link_libraries(mrtb_agent_main PUBLIC mrtb_agent mrtb_dds_run_files spdlog::spdlog CLI11::CLI11)
mrtb_layer(mrtb_agent_main 4 PEERS mrtb_agent)
# The one edge up: the process reads its trial through RunConfig (orchestrator/testbed's run files)
# until the process-facing trial description in sim/ (step B of the redesign) replaces it.
mrtb_layer_allow(mrtb_agent_main mrtb_dds_run_files "reads RunConfig; step B removes it")

add_executable(mrtb-agent src/agent_exe.cpp)
target_link_libraries(mrtb-agent PRIVATE mrtb_agent_main)
mrtb_layer(mrtb-agent 4 PEERS mrtb_agent_main)
