# Layer 0, no DDS: cells and grid, PyRandom, scenarios (load, generate, CSV), world truth, Gini, float
# format, hashes (FNV, SHA-256), input errors, output targets, the fatal-signal report.
add_library(mrtb_core STATIC src/cell.cpp src/csv.cpp src/fatal_signal.cpp src/format.cpp src/output_target.cpp
                             src/pyrandom.cpp src/scenario.cpp src/scratch_dir.cpp src/sha256.cpp src/truth.cpp)
target_include_directories(mrtb_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
mrtb_layer(mrtb_core 0)

add_subdirectory(test)
