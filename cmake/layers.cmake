# The layering of docs/architecture.md, checked at configure time.
#
#   mrtb_layer(<target> <layer> [PEERS <target>...])
#     records the layer of an mrtb target (library, executable or test); PEERS are the targets of the
#     same layer it may link (e.g. mrtb_testbed -> mrtb_orchestrator). Without PEERS a target links only
#     targets of lower layers.
#   mrtb_layer_allow(<from> <to> <why>)
#     lets one named edge to a higher layer stand (a known debt, said in docs/architecture.md).
#   mrtb_check_layers()
#     walks every recorded target's direct link dependencies and stops the configuration with a one-line
#     message at the first edge that points to a higher layer, or to a same-layer target not among its
#     PEERS.

function(mrtb_layer target layer)
  cmake_parse_arguments(L "" "" "PEERS" ${ARGN})
  set_property(TARGET ${target} PROPERTY MRTB_LAYER ${layer})
  set_property(TARGET ${target} PROPERTY MRTB_LAYER_PEERS ${L_PEERS})
  set_property(GLOBAL APPEND PROPERTY MRTB_LAYERED_TARGETS ${target})
endfunction()

function(mrtb_layer_allow from to why)
  set_property(TARGET ${from} APPEND PROPERTY MRTB_LAYER_ALLOWED ${to})
endfunction()

# The layer of `target` in `out` (empty if it has none).
function(mrtb_layer_of target out)
  set(layer "")
  if(TARGET ${target})
    get_target_property(aliased ${target} ALIASED_TARGET)
    if(aliased)
      set(target ${aliased})
    endif()
    get_target_property(layer ${target} MRTB_LAYER)
    if(NOT layer AND NOT layer STREQUAL "0")
      set(layer "")
    endif()
  endif()
  set(${out} "${layer}" PARENT_SCOPE)
endfunction()

function(mrtb_check_layers)
  get_property(targets GLOBAL PROPERTY MRTB_LAYERED_TARGETS)
  foreach(t ${targets})
    get_target_property(layer ${t} MRTB_LAYER)
    get_target_property(peers ${t} MRTB_LAYER_PEERS)
    get_target_property(allowed ${t} MRTB_LAYER_ALLOWED)
    get_target_property(type ${t} TYPE)
    get_target_property(dir ${t} SOURCE_DIR)
    file(RELATIVE_PATH dir ${CMAKE_SOURCE_DIR} ${dir})
    set(deps "")
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND deps ${direct})
      endif()
    endif()
    get_target_property(iface ${t} INTERFACE_LINK_LIBRARIES)
    if(iface)
      list(APPEND deps ${iface})
    endif()
    foreach(d ${deps})
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" d "${d}")
      mrtb_layer_of(${d} dlayer)
      if(dlayer STREQUAL "" OR d IN_LIST allowed)
        continue()
      endif()
      get_target_property(ddir ${d} SOURCE_DIR)
      file(RELATIVE_PATH ddir ${CMAKE_SOURCE_DIR} ${ddir})
      if(dlayer GREATER layer)
        message(FATAL_ERROR "layering: ${t} (layer ${layer}, ${dir}/) links ${d} (layer ${dlayer}, ${ddir}/); "
                            "a target links only lower layers (docs/architecture.md)")
      elseif(dlayer EQUAL layer AND NOT d IN_LIST peers)
        message(FATAL_ERROR "layering: ${t} (layer ${layer}, ${dir}/) links ${d} of its own layer (${ddir}/), "
                            "which is not among its peers (docs/architecture.md)")
      endif()
    endforeach()
  endforeach()
endfunction()
