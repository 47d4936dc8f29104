mrtb_gtest(test_analysis analysis MODULE mrtb_analysis SOURCES test_analysis.cpp test_analysis_outputs.cpp test_clocks.cpp)
