# Statistical analysis of a horizon-study result set: `mrtb analyze RESULTS_DIR` (issue 7).
file(GLOB MRTB_ANALYSIS_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(mrtb_analysis STATIC ${MRTB_ANALYSIS_SRC})
target_include_directories(mrtb_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_analysis PUBLIC mrtb_world Eigen3::Eigen CLI11::CLI11 PRIVATE yaml-cpp)
target_compile_features(mrtb_analysis PUBLIC cxx_std_20)
