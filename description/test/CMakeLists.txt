mrtb_gtest(test_description unit MODULE mrtb_description SOURCES test_trial_description.cpp test_args.cpp
           DEPENDS mrtb_test_greedy)
target_compile_definitions(test_description PRIVATE GREEDY_PLUGIN="$<TARGET_FILE:mrtb_test_greedy>")
