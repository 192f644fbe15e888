# lcm types: lcmtypes/*.lcm (package quadgrasp) -> C++ headers and a Python package, generated
# at build time into the build tree only (generated code is never committed).
#
# Provides
#   quadgrasp_lcmtypes        INTERFACE target: generated headers (<quadgrasp/TYPE.hpp>), the
#                             hand-written helper <qgbus.hpp>, links PkgConfig::LCM
#   quadgrasp_lcmtypes_gen    the generation target (part of ALL)
#   QG_LCMTYPES_PYTHON_DIR    folder to put on PYTHONPATH: packages `quadgrasp` (generated) and
#                             the helper module `qgbus`
#   QG_LCMTYPES_CPP_DIR       folder of the generated headers

# The one list of message definitions.
set(QG_LCM_TYPES
  status
  mesh_data
  object_load
  object_status
  planner_settings
  plan_request
  grasp_candidate
  grasp_plan
  execute_request
  execute_status
  trial_result
  arm_state
  snapshot_request
  snapshot
  heartbeat
)

# lcm-gen: the Python code comes from the venv's lcm-gen (beside ${QG_PYTHON}) when there is one,
# else the system's. The C++ code must come from an lcm-gen of the same version as the C++
# library it compiles against (pkg-config lcm): lcm-gen 1.5.3's C++ for nested types does not
# compile against LCM 1.3.1's lcm_coretypes.h (__lcm_hash_ptr changed). Fingerprints and wire
# format are identical across these versions (tests check C++ <-> Python).
set(_qg_lcm_gen_hints)
if(IS_ABSOLUTE "${QG_PYTHON}")
  get_filename_component(_qg_py_bin "${QG_PYTHON}" DIRECTORY)
  list(APPEND _qg_lcm_gen_hints "${_qg_py_bin}")
endif()
find_program(QG_LCM_GEN NAMES lcm-gen HINTS ${_qg_lcm_gen_hints} /usr/bin
             DOC "lcm-gen for the Python code of the quadgrasp message types")
if(NOT QG_LCM_GEN)
  message(FATAL_ERROR "lcm-gen not found: install liblcm-bin/liblcm-dev or `pip install lcm` in the venv")
endif()

function(_qg_lcm_gen_version exe out)
  execute_process(COMMAND "${exe}" --version OUTPUT_VARIABLE _v ERROR_VARIABLE _e
                  RESULT_VARIABLE _rc OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REGEX MATCH "[0-9]+\\.[0-9]+(\\.[0-9]+)?" _v "${_v} ${_e}")
  set(${out} "${_v}" PARENT_SCOPE)
endfunction()

_qg_lcm_gen_version("${QG_LCM_GEN}" _qg_gen_py_version)
if(NOT QG_LCM_GEN_CPP)
  set(_qg_cpp_gen "")
  if(_qg_gen_py_version VERSION_EQUAL LCM_VERSION)
    set(_qg_cpp_gen "${QG_LCM_GEN}")
  else()
    foreach(_cand "${LCM_PREFIX}/bin/lcm-gen" /usr/bin/lcm-gen /usr/local/bin/lcm-gen)
      if(EXISTS "${_cand}")
        _qg_lcm_gen_version("${_cand}" _cv)
        if(_cv VERSION_EQUAL LCM_VERSION)
          set(_qg_cpp_gen "${_cand}")
          break()
        endif()
      endif()
    endforeach()
  endif()
  if(NOT _qg_cpp_gen)
    message(WARNING "no lcm-gen of version ${LCM_VERSION} (the C++ LCM library) found; using "
                    "${QG_LCM_GEN} (${_qg_gen_py_version}) for C++ too: nested types may not compile")
    set(_qg_cpp_gen "${QG_LCM_GEN}")
  endif()
  set(QG_LCM_GEN_CPP "${_qg_cpp_gen}" CACHE FILEPATH
      "lcm-gen for the C++ code of the quadgrasp message types (same version as the LCM library)")
endif()
_qg_lcm_gen_version("${QG_LCM_GEN_CPP}" _qg_gen_cpp_version)
message(STATUS "quadgrasp lcmtypes: Python from ${QG_LCM_GEN} (${_qg_gen_py_version}), "
               "C++ from ${QG_LCM_GEN_CPP} (${_qg_gen_cpp_version}; LCM library ${LCM_VERSION})")

set(_qg_gen_dir "${CMAKE_CURRENT_BINARY_DIR}")
set(_qg_cpp_dir "${_qg_gen_dir}/cpp")
set(_qg_py_dir  "${_qg_gen_dir}/python")

set(_qg_lcm_files)
set(_qg_cpp_out)
set(_qg_py_out "${_qg_py_dir}/quadgrasp/__init__.py")
foreach(t IN LISTS QG_LCM_TYPES)
  list(APPEND _qg_lcm_files "${CMAKE_CURRENT_SOURCE_DIR}/${t}.lcm")
  list(APPEND _qg_cpp_out "${_qg_cpp_dir}/quadgrasp/${t}.hpp")
  list(APPEND _qg_py_out  "${_qg_py_dir}/quadgrasp/${t}.py")
endforeach()

# One lcm-gen run per language over all files (the Python __init__.py lists every type). The old output is
# removed first so a renamed or deleted type leaves nothing stale behind.
add_custom_command(
  OUTPUT ${_qg_cpp_out} ${_qg_py_out}
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${_qg_cpp_dir}/quadgrasp" "${_qg_py_dir}/quadgrasp"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${_qg_cpp_dir}" "${_qg_py_dir}"
  COMMAND "${QG_LCM_GEN_CPP}" -x --cpp-std c++11 --cpp-hpath "${_qg_cpp_dir}" ${_qg_lcm_files}
  COMMAND ${CMAKE_COMMAND} -DDIR=${_qg_cpp_dir} -P "${CMAKE_CURRENT_SOURCE_DIR}/harden.cmake"
  COMMAND "${QG_LCM_GEN}" -p --ppath "${_qg_py_dir}" ${_qg_lcm_files}
  DEPENDS ${_qg_lcm_files} "${QG_LCM_GEN}" "${QG_LCM_GEN_CPP}" "${CMAKE_CURRENT_LIST_FILE}"
          "${CMAKE_CURRENT_SOURCE_DIR}/harden.cmake"
  COMMENT "lcm-gen: ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm -> C++ and Python"
  VERBATIM)

# The hand-written Python helper goes beside the generated package.
add_custom_command(
  OUTPUT "${_qg_py_dir}/qgbus.py"
  COMMAND ${CMAKE_COMMAND} -E copy "${CMAKE_CURRENT_SOURCE_DIR}/python/qgbus.py" "${_qg_py_dir}/qgbus.py"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/python/qgbus.py"
  COMMENT "lcmtypes: qgbus.py -> ${_qg_py_dir}"
  VERBATIM)

add_custom_target(quadgrasp_lcmtypes_gen ALL
  DEPENDS ${_qg_cpp_out} ${_qg_py_out} "${_qg_py_dir}/qgbus.py"
  SOURCES ${_qg_lcm_files} include/qgbus.hpp include/qgbus_process.hpp python/qgbus.py)

add_library(quadgrasp_lcmtypes INTERFACE)
# generated headers as SYSTEM: the project's -Wpedantic/-Wshadow stay quiet about lcm-gen's code
target_include_directories(quadgrasp_lcmtypes SYSTEM INTERFACE "$<BUILD_INTERFACE:${_qg_cpp_dir}>")
target_include_directories(quadgrasp_lcmtypes INTERFACE
  "$<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>")
target_link_libraries(quadgrasp_lcmtypes INTERFACE PkgConfig::LCM)
add_dependencies(quadgrasp_lcmtypes quadgrasp_lcmtypes_gen)

set(QG_LCMTYPES_PYTHON_DIR "${_qg_py_dir}" CACHE INTERNAL
    "PYTHONPATH entry for the generated quadgrasp Python package and qgbus")
set(QG_LCMTYPES_CPP_DIR "${_qg_cpp_dir}" CACHE INTERNAL
    "include folder of the generated quadgrasp C++ headers")
