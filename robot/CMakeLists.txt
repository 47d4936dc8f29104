# Layer 1, no DDS: message payloads, A* planner, robot shell, allocator interface, the allocators
# (ACBBA, PI, HIPC, nearest) and the allocator plugin loader.
add_library(mrtb_robot STATIC src/acbba.cpp src/allocator.cpp src/hipc.cpp src/message.cpp src/nearest.cpp src/pi.cpp
                              src/planner.cpp src/plugin_allocator.cpp src/shell.cpp)
target_include_directories(mrtb_robot PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(mrtb_robot PUBLIC mrtb_core ${CMAKE_DL_LIBS})
mrtb_layer(mrtb_robot 1)
# The allocator plugin interface alone (header-only C ABI + C++ helper, mrtb/plugin/): what a plugin
# compiles against.
add_library(mrtb_allocator_plugin INTERFACE)
target_include_directories(mrtb_allocator_plugin INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(mrtb_allocator_plugin INTERFACE cxx_std_17)
mrtb_layer(mrtb_allocator_plugin 1)

add_subdirectory(test)
