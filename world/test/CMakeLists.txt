mrtb_gtest(test_world unit MODULE mrtb_world SOURCES test_outcome_io.cpp test_stall_watch.cpp)
