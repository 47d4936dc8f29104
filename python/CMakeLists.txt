# Layer 2, no DDS: the PYTHON allocator plugin (docs/python.md), a shared library that embeds the
# CPython of MRTB_PYTHON (default /usr/bin/python3, whose Debian packages pybind11-dev and
# python3-pybind11 match it) and runs a Python class as a robot's allocator through the C plugin ABI.
set(MRTB_PYTHON /usr/bin/python3 CACHE FILEPATH "The Python interpreter whose libpython the PYTHON allocator embeds")
set(Python3_EXECUTABLE ${MRTB_PYTHON})
find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Embed)
find_path(MRTB_PYBIND11_INCLUDE pybind11/embed.h REQUIRED HINTS ${Python3_INCLUDE_DIRS})
# The soname of libpython, made global at start-up so that extension modules find its symbols.
file(REAL_PATH "${Python3_LIBRARIES}" _mrtb_libpython)
execute_process(COMMAND objdump -p ${_mrtb_libpython} OUTPUT_VARIABLE _mrtb_objdump)
string(REGEX MATCH "SONAME +([^\n ]+)" _ "${_mrtb_objdump}")
set(MRTB_LIBPYTHON_SONAME ${CMAKE_MATCH_1})
if(NOT MRTB_LIBPYTHON_SONAME)
  message(FATAL_ERROR "cannot read the soname of ${_mrtb_libpython}")
endif()

include(GNUInstallDirs)
add_library(mrtb_python_allocator MODULE src/python_allocator.cpp src/python_glue.cpp)
target_include_directories(mrtb_python_allocator SYSTEM PRIVATE ${MRTB_PYBIND11_INCLUDE})
target_link_libraries(mrtb_python_allocator PRIVATE mrtb_allocator_plugin Python3::Python)
target_compile_definitions(mrtb_python_allocator PRIVATE MRTB_LIBPYTHON_SONAME="${MRTB_LIBPYTHON_SONAME}"
                                                         MRTB_PYTHON_EXECUTABLE="${MRTB_PYTHON}")
# pybind11 wants hidden symbols; the plugin exports only its entry point.
set_target_properties(mrtb_python_allocator PROPERTIES
  CXX_VISIBILITY_PRESET hidden OUTPUT_NAME mrtb_python
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib/mrtb/plugins)
mrtb_layer(mrtb_python_allocator 2)
install(TARGETS mrtb_python_allocator LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/mrtb/plugins)

# The Python package `mrtb` (docs/python.md): pure Python over the `mrtb` tool, for MRTB_PYTHON (pandas
# from Debian's python3-pandas). The build tree's copy is build/python/mrtb (PYTHONPATH=build/python);
# the installed one is P/lib/mrtb/python/mrtb. _build.py names the tool each copy drives.
set(MRTB_PY_PACKAGE_DIR ${CMAKE_BINARY_DIR}/python/mrtb)
file(GLOB _mrtb_py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mrtb/*.py)
set(_mrtb_py_outputs "")
foreach(f ${_mrtb_py_sources})
  get_filename_component(n ${f} NAME)
  add_custom_command(OUTPUT ${MRTB_PY_PACKAGE_DIR}/${n} COMMAND ${CMAKE_COMMAND} -E copy ${f} ${MRTB_PY_PACKAGE_DIR}/${n}
                     DEPENDS ${f} VERBATIM)
  list(APPEND _mrtb_py_outputs ${MRTB_PY_PACKAGE_DIR}/${n})
endforeach()
file(GENERATE OUTPUT ${MRTB_PY_PACKAGE_DIR}/_build.py
     CONTENT "MRTB_EXECUTABLE = \"$<TARGET_FILE:mrtb>\"\n")
add_custom_target(mrtb_python_package ALL DEPENDS ${_mrtb_py_outputs})
install(FILES ${_mrtb_py_sources} DESTINATION ${CMAKE_INSTALL_LIBDIR}/mrtb/python/mrtb)
install(CODE "file(WRITE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}/mrtb/python/mrtb/_build.py\"
  \"MRTB_EXECUTABLE = \\\"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/mrtb\\\"\\n\")")
