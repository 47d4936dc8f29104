# Channel models: delivery decisions and delays (no DDS).
file(GLOB MRTB_NETEM_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_netem STATIC ${MRTB_NETEM_SRC})
target_include_directories(mrtb_netem PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(mrtb_netem PUBLIC mrtb_world)
