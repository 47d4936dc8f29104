mrtb_gtest(test_testbed unit MODULE mrtb_testbed SOURCES test_testbed.cpp DEPENDS mrtb)
