# Layer 5: batch campaigns: factor expansion, a durable journal, K runs at a time, shards and merge
# (`mrtb campaign`, `mrtb merge`).
find_package(Threads REQUIRED)
add_library(mrtb_campaign STATIC src/attempt.cpp src/campaign.cpp src/campaign_parse.cpp src/cli.cpp src/execute.cpp
            src/folder.cpp src/journal.cpp src/merge.cpp src/progress.cpp)
target_include_directories(mrtb_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_campaign PUBLIC mrtb_orchestrator Threads::Threads)
mrtb_layer(mrtb_campaign 5 PEERS mrtb_orchestrator)

add_subdirectory(test)
