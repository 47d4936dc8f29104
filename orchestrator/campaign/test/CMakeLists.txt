mrtb_gtest(test_campaign campaign MODULE mrtb_campaign
           SOURCES test_campaign.cpp test_campaign_journal.cpp test_campaign_run.cpp test_merge_again.cpp test_shards.cpp
           DEPENDS mrtb)
# Allocator specs: the example plugin (tests/plugin builds it) in two parameter sets.
mrtb_gtest(test_campaign_specs campaign MODULE mrtb_campaign SOURCES test_campaign_specs.cpp
           DEPENDS mrtb mrtb_test_greedy)
target_compile_definitions(test_campaign_specs PRIVATE GREEDY_PLUGIN="$<TARGET_FILE:mrtb_test_greedy>")
