# World truth, scenarios, randomness, metrics and tables (no DDS).
file(GLOB MRTB_WORLD_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_world STATIC ${MRTB_WORLD_SRC})
target_include_directories(mrtb_world PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)

# The simulation: bus, scheduler, world core and the in-process runner (no DDS).
file(GLOB MRTB_SIM_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sim/src/*.cpp)
add_library(mrtb_sim STATIC ${MRTB_SIM_SRC})
target_include_directories(mrtb_sim PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/sim/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(mrtb_sim PUBLIC mrtb_agents mrtb_netem mrtb_world)

# DDS adapter and process (the only place here that includes DDS headers).
add_subdirectory(dds)
