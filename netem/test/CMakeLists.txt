mrtb_gtest(test_netem netem MODULE mrtb_netem SOURCES test_models.cpp test_rate.cpp test_netem_shim.cpp
           test_ge_bursts.cpp)
