# Configuration loading (YAML), run orchestration and the `mrtb` command-line tool.
file(GLOB MRTB_ORCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER MRTB_ORCH_SRC EXCLUDE REGEX ".*/main\\.cpp$")
add_library(mrtb_orchestrator STATIC ${MRTB_ORCH_SRC})
target_include_directories(mrtb_orchestrator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_orchestrator PUBLIC mrtb_sim yaml-cpp spdlog::spdlog CLI11::CLI11 PRIVATE ${CURSES_LIBRARIES})
target_include_directories(mrtb_orchestrator PRIVATE ${CURSES_INCLUDE_DIRS})
target_include_directories(mrtb_orchestrator PRIVATE ${MRTB_GENERATED_DIR})
add_dependencies(mrtb_orchestrator mrtb_git_version)
target_compile_definitions(mrtb_orchestrator PRIVATE MRTB_VERSION="${PROJECT_VERSION}" MRTB_CYCLONEDDS_VERSION="${CycloneDDS_VERSION}"
                           MRTB_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

add_subdirectory(analysis)
add_subdirectory(testbed)
add_subdirectory(campaign)

add_executable(mrtb ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
target_link_libraries(mrtb PRIVATE mrtb_orchestrator mrtb_analysis mrtb_testbed mrtb_campaign)
