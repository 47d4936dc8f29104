# Layer 6: the `mrtb` command-line tool.
add_executable(mrtb main.cpp)
target_link_libraries(mrtb PRIVATE mrtb_orchestrator mrtb_analysis mrtb_testbed mrtb_campaign)
mrtb_layer(mrtb 6)
