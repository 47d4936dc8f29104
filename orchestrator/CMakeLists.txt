# Configuration loading (YAML), run orchestration and the `mrtb` command-line tool.
file(GLOB MRTB_ORCH_SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(FILTER MRTB_ORCH_SRC EXCLUDE REGEX ".*/main\\.cpp$")
add_library(mrtb_orchestrator STATIC ${MRTB_ORCH_SRC})
target_include_directories(mrtb_orchestrator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(mrtb_orchestrator PUBLIC mrtb_sim yaml-cpp spdlog::spdlog CLI11::CLI11)
target_compile_definitions(mrtb_orchestrator PRIVATE MRTB_GIT_COMMIT="${MRTB_GIT_COMMIT}"
                           MRTB_VERSION="${PROJECT_VERSION}" MRTB_CYCLONEDDS_VERSION="${CycloneDDS_VERSION}"
                           MRTB_DEFAULT_SHARED_DIR="${MRTB_SHARED_DIR}")

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/analysis/CMakeLists.txt)
  add_subdirectory(analysis)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/dds/CMakeLists.txt)
  add_subdirectory(dds)
endif()

add_executable(mrtb ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
target_link_libraries(mrtb PRIVATE mrtb_orchestrator)
if(TARGET mrtb_analysis)
  target_link_libraries(mrtb PRIVATE mrtb_analysis)
  target_compile_definitions(mrtb PRIVATE MRTB_HAVE_ANALYSIS=1)
endif()
if(TARGET mrtb_dds_orchestrator)
  target_link_libraries(mrtb PRIVATE mrtb_dds_orchestrator)
  target_compile_definitions(mrtb PRIVATE MRTB_HAVE_DDS=1)
endif()
