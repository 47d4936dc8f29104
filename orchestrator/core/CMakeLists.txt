# Layer 5: strict YAML config, run folders, the runner registry, the `mrtb` subcommands run / scenarios /
# oracle / replay / view.
add_library(mrtb_orchestrator STATIC src/cmd_oracle.cpp src/cmd_replay.cpp src/cmd_run.cpp
                                     src/cmd_scenarios.cpp src/config.cpp src/find_scale.cpp src/observe.cpp src/picture.cpp src/oracle.cpp
                                     src/run_folder.cpp src/runner.cpp src/signals.cpp src/view.cpp src/worker_process.cpp)
target_include_directories(mrtb_orchestrator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_orchestrator PUBLIC mrtb_description mrtb_sim yaml-cpp spdlog::spdlog CLI11::CLI11 PRIVATE ${CURSES_LIBRARIES})
target_include_directories(mrtb_orchestrator PRIVATE ${CURSES_INCLUDE_DIRS})
target_compile_definitions(mrtb_orchestrator PRIVATE MRTB_CYCLONEDDS_VERSION="${CycloneDDS_VERSION}"
                           MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
mrtb_layer(mrtb_orchestrator 5)

add_subdirectory(test)
