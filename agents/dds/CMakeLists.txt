# DDS adapters shared by the testbed processes (topics, QoS, matching, payload <-> IDL, exact text forms,
# the generated Cyclone configuration), the robot (dds::Agent), and the robot process mrtb-agent.
add_library(mrtb_dds STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/common.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/cyclone_xml.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/trial_files.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/agent.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/agent_realtime.cpp)
target_include_directories(mrtb_dds PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_dds PUBLIC mrtb_idl mrtb_sim CycloneDDS::ddsc yaml-cpp spdlog::spdlog)

# The robot process's main (agent_main), for mrtb-agent and for mrtb-zygote's children.
add_library(mrtb_dds_agent_main STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/agent_main.cpp)
target_link_libraries(mrtb_dds_agent_main PUBLIC mrtb_dds mrtb_dds_run_files spdlog::spdlog CLI11::CLI11)
add_executable(mrtb-agent ${CMAKE_CURRENT_SOURCE_DIR}/src/agent_exe.cpp)
target_link_libraries(mrtb-agent PRIVATE mrtb_dds_agent_main)
