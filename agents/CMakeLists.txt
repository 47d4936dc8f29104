# Robot shell, A* planner, allocator interface and allocators (no DDS).
file(GLOB MRTB_AGENTS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_agents STATIC ${MRTB_AGENTS_SRC})
target_include_directories(mrtb_agents PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# The allocator plugin interface alone (header-only C ABI + C++ helper): what a plugin compiles against.
add_library(mrtb_allocator_plugin INTERFACE)
target_include_directories(mrtb_allocator_plugin INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_compile_features(mrtb_allocator_plugin INTERFACE cxx_std_17)
target_link_libraries(mrtb_agents PUBLIC mrtb_world ${CMAKE_DL_LIBS})

# DDS adapter and process (the only place here that includes DDS headers).
add_subdirectory(dds)
