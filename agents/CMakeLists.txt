# Robot shell, A* planner, allocator interface and allocators (no DDS).
file(GLOB MRTB_AGENTS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_agents STATIC ${MRTB_AGENTS_SRC})
target_include_directories(mrtb_agents PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_agents PUBLIC mrtb_world)

# DDS adapter and process (the only place here that includes DDS headers).
add_subdirectory(dds)
