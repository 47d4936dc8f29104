# Batch campaigns (issue 6): factor expansion, a durable journal, K runs at a time, shards and merge.
file(GLOB MRTB_CAMPAIGN_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_campaign STATIC ${MRTB_CAMPAIGN_SRC})
target_include_directories(mrtb_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_campaign PUBLIC mrtb_orchestrator)
find_package(Threads REQUIRED)
target_link_libraries(mrtb_campaign PUBLIC Threads::Threads)
