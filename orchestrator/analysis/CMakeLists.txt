# Layer 5: statistical analysis of a horizon-study result set, `mrtb analyze RESULTS_DIR`.
add_library(mrtb_analysis STATIC src/analyze.cpp src/baselines_output.cpp src/cli.cpp src/clocks.cpp src/clocks_output.cpp src/csv_tables.cpp src/figures.cpp src/gnuplot.cpp src/output.cpp
            src/report.cpp src/report_sweep.cpp src/stats.cpp src/table.cpp)
target_include_directories(mrtb_analysis PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_analysis PUBLIC mrtb_core Eigen3::Eigen CLI11::CLI11 PRIVATE yaml-cpp)
target_compile_features(mrtb_analysis PUBLIC cxx_std_20)
mrtb_layer(mrtb_analysis 5)

add_subdirectory(test)
