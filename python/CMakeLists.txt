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
