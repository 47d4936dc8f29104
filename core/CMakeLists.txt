# Layer 0, no DDS: cells and grid, PyRandom, scenarios (load, generate, CSV), world truth, Gini, float
# format, hashes, input errors, output targets.
add_library(mrtb_core STATIC src/cell.cpp src/csv.cpp src/format.cpp src/output_target.cpp src/pyrandom.cpp
                             src/scenario.cpp src/truth.cpp)
target_include_directories(mrtb_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
mrtb_layer(mrtb_core 0)

add_subdirectory(test)
