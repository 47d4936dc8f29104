# Layer 4: the world process. mrtb_world is dds::World, the DDS adapter around one TrialEngine, and
# the exact outcome (de)serialisation the orchestrator reads back; mrtb_world_main is the process's
# main (world_main), for mrtb-world and for mrtb-zygote's children. The process is given a trial
# description (description/) and nothing of the orchestrator.
add_library(mrtb_world STATIC src/outcome_io.cpp src/stall_watch.cpp src/world.cpp src/world_dispatch.cpp src/world_link.cpp src/world_realtime.cpp)
target_include_directories(mrtb_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_world PUBLIC mrtb_link mrtb_description mrtb_sim yaml-cpp spdlog::spdlog)
mrtb_layer(mrtb_world 4)

add_library(mrtb_world_main STATIC src/world_main.cpp)
target_link_libraries(mrtb_world_main PUBLIC mrtb_world mrtb_description spdlog::spdlog)
mrtb_layer(mrtb_world_main 4 PEERS mrtb_world)

add_executable(mrtb-world src/world_exe.cpp)
target_link_libraries(mrtb-world PRIVATE mrtb_world_main)
mrtb_layer(mrtb-world 4 PEERS mrtb_world_main)
# Nothing of the orchestrator, directly or through any library (tests/links checks the binary too).
mrtb_forbid_links(mrtb-world BELOW_LAYER 5 NAMES CLI11::CLI11 CLI11 MATCHING "curses|libform")

add_subdirectory(test)
