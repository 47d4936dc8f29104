# `cmake --install build --prefix P`: the binaries (mrtb, mrtb-world, mrtb-agent, mrtb-zygote) in P/bin, the public
# headers in P/include, the policy libraries (no DDS) in P/lib, and the CMake package in
# P/lib/cmake/mrtb, so an out-of-tree project does find_package(mrtb) (examples/allocator-plugin):
#   mrtb::allocator_plugin  the plugin interface (header-only; all a plugin needs)
#   mrtb::core, mrtb::netem, mrtb::robot, mrtb::sim  the simulation libraries (to test a plugin in-process)
#   mrtb_EXECUTABLE, mrtb_BIN_DIR, mrtb_PLUGIN_DIR  the installed mrtb and the default plugin folder
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(MRTB_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/mrtb)

foreach(t mrtb mrtb-world mrtb-agent mrtb-zygote)
  # The installed programs find their shared libraries (Cyclone DDS, yaml-cpp) where the build did.
  set_target_properties(${t} PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
endforeach()
install(TARGETS mrtb mrtb-world mrtb-agent mrtb-zygote RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

set_target_properties(mrtb_core PROPERTIES EXPORT_NAME core)
set_target_properties(mrtb_netem PROPERTIES EXPORT_NAME netem)
set_target_properties(mrtb_robot PROPERTIES EXPORT_NAME robot)
set_target_properties(mrtb_sim PROPERTIES EXPORT_NAME sim)
set_target_properties(mrtb_allocator_plugin PROPERTIES EXPORT_NAME allocator_plugin)
foreach(t mrtb_core mrtb_netem mrtb_robot mrtb_sim)
  target_compile_features(${t} INTERFACE cxx_std_20)
endforeach()
install(TARGETS mrtb_core mrtb_netem mrtb_robot mrtb_sim mrtb_allocator_plugin EXPORT mrtbTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
foreach(d core/include netem/include robot/include sim/include)
  install(DIRECTORY ${CMAKE_SOURCE_DIR}/${d}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} FILES_MATCHING PATTERN "*.h" PATTERN "*.hpp")
endforeach()
install(EXPORT mrtbTargets NAMESPACE mrtb:: DESTINATION ${MRTB_INSTALL_CMAKEDIR})
# The default plugin folder (allocator.plugin search path: <bin>/../lib/mrtb/plugins).
install(DIRECTORY DESTINATION ${CMAKE_INSTALL_LIBDIR}/mrtb/plugins)

configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/mrtbConfig.cmake.in ${CMAKE_BINARY_DIR}/mrtbConfig.cmake
                              INSTALL_DESTINATION ${MRTB_INSTALL_CMAKEDIR}
                              PATH_VARS CMAKE_INSTALL_BINDIR CMAKE_INSTALL_LIBDIR)
# 0.x: a minor version bump may break the API.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/mrtbConfigVersion.cmake VERSION ${PROJECT_VERSION}
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/mrtbConfig.cmake ${CMAKE_BINARY_DIR}/mrtbConfigVersion.cmake
        DESTINATION ${MRTB_INSTALL_CMAKEDIR})

# Shipped data: the stored reference trials (`mrtb oracle`'s default: P/share/mrtb/data/reference) and the
# configs, scenario files included.
install(DIRECTORY ${CMAKE_SOURCE_DIR}/data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mrtb/data)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/configs/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mrtb/configs)
