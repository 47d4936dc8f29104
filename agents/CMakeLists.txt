# Layer 4: the robot agent process. mrtb_agent is dds::Agent, the DDS adapter around one RobotShell and
# the netem shim; mrtb_agent_main is the process's main (agent_main), for mrtb-agent and for
# mrtb-zygote's children. The process is given a trial description (description/) and nothing of the
# orchestrator.
add_library(mrtb_agent STATIC src/agent.cpp src/agent_dispatch.cpp src/agent_realtime.cpp)
target_include_directories(mrtb_agent PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_agent PUBLIC mrtb_link)
mrtb_layer(mrtb_agent 4)

add_library(mrtb_agent_main STATIC src/agent_main.cpp)
target_link_libraries(mrtb_agent_main PUBLIC mrtb_agent mrtb_description spdlog::spdlog)
mrtb_layer(mrtb_agent_main 4 PEERS mrtb_agent)

add_executable(mrtb-agent src/agent_exe.cpp)
target_link_libraries(mrtb-agent PRIVATE mrtb_agent_main)
mrtb_layer(mrtb-agent 4 PEERS mrtb_agent_main)
# Nothing of the orchestrator, directly or through any library (tests/links checks the binary too).
mrtb_forbid_links(mrtb-agent BELOW_LAYER 5 NAMES CLI11::CLI11 CLI11 MATCHING "curses|libform")
