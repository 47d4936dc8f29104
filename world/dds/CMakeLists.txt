# The DDS world (dds::World), its process mrtb-world, and the exact outcome (de)serialisation shared with the orchestrator.
add_library(mrtb_dds_world STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/outcome_io.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/world.cpp
            ${CMAKE_CURRENT_SOURCE_DIR}/src/world_realtime.cpp ${CMAKE_CURRENT_SOURCE_DIR}/src/stall_watch.cpp)
target_include_directories(mrtb_dds_world PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_dds_world PUBLIC mrtb_dds mrtb_sim yaml-cpp spdlog::spdlog)

# The world process's main (world_main), for mrtb-world and for mrtb-zygote's children.
add_library(mrtb_dds_world_main STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/world_main.cpp)
target_link_libraries(mrtb_dds_world_main PUBLIC mrtb_dds_world mrtb_dds_run_files spdlog::spdlog CLI11::CLI11)
add_executable(mrtb-world ${CMAKE_CURRENT_SOURCE_DIR}/src/world_exe.cpp)
target_link_libraries(mrtb-world PRIVATE mrtb_dds_world_main)
