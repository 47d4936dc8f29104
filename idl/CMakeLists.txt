# DDS types of the testbed: mrtb_types.idl -> mrtb_types.{c,h} by idlc (Cyclone DDS 0.10.2 C backend).
idlc_generate(TARGET mrtb_idl_gen FILES ${CMAKE_CURRENT_SOURCE_DIR}/mrtb_types.idl DEFAULT_EXTENSIBILITY final)
# A static library around the generated C (the idlc target is an INTERFACE library whose sources would
# be compiled into every consumer).
add_library(mrtb_idl STATIC ${CMAKE_CURRENT_BINARY_DIR}/mrtb_types.c)
set_source_files_properties(${CMAKE_CURRENT_BINARY_DIR}/mrtb_types.c PROPERTIES GENERATED TRUE)
add_dependencies(mrtb_idl mrtb_idl_gen_generate)
target_include_directories(mrtb_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(mrtb_idl PUBLIC CycloneDDS::ddsc)
set_target_properties(mrtb_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
