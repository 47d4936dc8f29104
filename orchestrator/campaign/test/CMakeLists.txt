mrtb_gtest(test_campaign campaign MODULE mrtb_campaign
           SOURCES test_campaign.cpp test_campaign_journal.cpp test_campaign_run.cpp test_merge_again.cpp test_shards.cpp
           DEPENDS mrtb)
