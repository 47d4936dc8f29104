mrtb_gtest(test_core world MODULE mrtb_core SOURCES test_fatal_signal.cpp test_pyrandom.cpp test_scenarios.cpp
           test_sha256.cpp test_truth.cpp)
