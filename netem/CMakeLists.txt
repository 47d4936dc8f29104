# Layer 1, no DDS: channel models (delivery decisions, delays, bandwidth) and the netem shim that holds,
# releases and drops a receiver's samples by them.
add_library(mrtb_netem STATIC src/channel.cpp src/model_text.cpp src/netem_shim.cpp)
target_include_directories(mrtb_netem PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(mrtb_netem PUBLIC mrtb_core)
mrtb_layer(mrtb_netem 1)

add_subdirectory(test)
