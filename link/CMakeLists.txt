# Layer 3: what every testbed process shares over DDS: topics, QoS, endpoint identity, matching,
# payload <-> IDL, the generated Cyclone configuration, the control link (its policy in plain C++:
# numbering, dedup, copies, retry rounds; its DDS writers and readers; the typed commands), and the
# fiber the agent's command loop runs in.
add_library(mrtb_link STATIC src/common.cpp src/commands.cpp src/control_link.cpp src/cyclone_xml.cpp src/fiber.cpp)
target_include_directories(mrtb_link PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_link PUBLIC mrtb_idl mrtb_sim CycloneDDS::ddsc yaml-cpp spdlog::spdlog)
mrtb_layer(mrtb_link 3 PEERS mrtb_idl)

add_subdirectory(test)
