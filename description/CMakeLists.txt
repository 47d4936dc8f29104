# Layer 3: what a testbed process is given, without the orchestrator: the trial description (the
# TrialSpec plus the clock, scale and event-log wish, one YAML file), the strict YAML helpers and the
# trial's config sections (allocator, channel, timing, planner, shell, caps) that the run config's
# loader shares, the exact text forms, the process command line and the build's version strings.
add_library(mrtb_description STATIC src/args.cpp src/channel_yaml.cpp src/python_allocator_config.cpp src/sections.cpp src/text_forms.cpp
                                    src/trial_description.cpp src/version.cpp src/yaml_util.cpp)
target_include_directories(mrtb_description PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(mrtb_description PRIVATE ${MRTB_GENERATED_DIR})
target_link_libraries(mrtb_description PUBLIC mrtb_sim yaml-cpp)
add_dependencies(mrtb_description mrtb_git_version)
target_compile_definitions(mrtb_description PRIVATE MRTB_VERSION="${PROJECT_VERSION}")
mrtb_layer(mrtb_description 3)

add_subdirectory(test)
