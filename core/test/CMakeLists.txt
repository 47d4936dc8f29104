mrtb_gtest(test_core world MODULE mrtb_core SOURCES test_pyrandom.cpp test_scenarios.cpp test_truth.cpp)
