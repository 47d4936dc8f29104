# Layer 2, no DDS: the trial engine (one trial loop for both runners), the in-process runner, the
# tables, the event log, the collision rule of both clocks and the real-time referee.
add_library(mrtb_sim STATIC src/collisions.cpp src/event_log.cpp src/event_log_read.cpp src/realtime_referee.cpp src/tables.cpp
            src/trial.cpp)
target_include_directories(mrtb_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(mrtb_sim PUBLIC mrtb_robot mrtb_netem mrtb_core)
mrtb_layer(mrtb_sim 2)

add_subdirectory(test)
