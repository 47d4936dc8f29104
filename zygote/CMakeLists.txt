# Layer 4: mrtb-zygote, mrtb-agent's and mrtb-world's code loaded once, forking ready-loaded children on
# request; mrtb_zygote_proto is the wire format it shares with its client (orchestrator/testbed's
# zygote.cpp). Bound now, so its children find every symbol already resolved.
add_library(mrtb_zygote_proto INTERFACE)
target_include_directories(mrtb_zygote_proto INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
mrtb_layer(mrtb_zygote_proto 4)

add_executable(mrtb-zygote src/zygote_main.cpp)
target_link_libraries(mrtb-zygote PRIVATE mrtb_zygote_proto mrtb_agent_main mrtb_world_main)
target_link_options(mrtb-zygote PRIVATE -Wl,-z,now)
mrtb_layer(mrtb-zygote 4 PEERS mrtb_zygote_proto mrtb_agent_main mrtb_world_main)
mrtb_forbid_links(mrtb-zygote BELOW_LAYER 5 NAMES CLI11::CLI11 CLI11 MATCHING "curses|libform")
