mrtb_gtest(test_link unit MODULE mrtb_link SOURCES test_link.cpp test_control_link.cpp test_commands.cpp test_fiber.cpp)
