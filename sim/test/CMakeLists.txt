mrtb_gtest(test_sim world MODULE mrtb_sim SOURCES test_engine.cpp test_realtime_referee.cpp test_realtime_verdict.cpp)
