# Stage 7, contact and stability (docs/method.md, "Contact and stability (stage 7)").
# Included from plugin/CMakeLists.txt: paths are relative to plugin/.
target_sources(quadgrasp PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/src/contact/contact.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/contact/pad_contact.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/contact/stability.cpp
)
# The grid integration's per-node loops select between values computed for every node; GCC
# vectorises them only when a square root need not set errno and a comparison or a division
# of values never used may be computed (no trap). Neither changes any value computed (and
# without them the code computes the same, only slower).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/contact/pad_contact.cpp
    PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math")
endif()

qg_unit_test(contact_test src/contact/test/contact_test.cpp)
qg_unit_test(pad_contact_test src/contact/test/pad_contact_test.cpp)
qg_unit_test(pad_contact_reference_test src/contact/test/pad_contact_reference_test.cpp)
qg_unit_test(stability_test src/contact/test/stability_test.cpp)

# quadgrasp_contact: closed forms, reference integrals, Fig. 9 data, the stability index.
add_executable(quadgrasp_contact
  ${CMAKE_CURRENT_SOURCE_DIR}/tools/contact_main.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tools/json.cpp)
target_link_libraries(quadgrasp_contact PRIVATE quadgrasp)
target_compile_options(quadgrasp_contact PRIVATE ${QG_WARNINGS})

# Python tests of the command line: errors and exit codes, e_n and Fig. 9 properties, the
# stability index against an independent 6-D convex hull, and the Fig. 9 plotting script.
set(_qg_contact_env
  "PYTHONDONTWRITEBYTECODE=1"
  "QG_CONTACT=$<TARGET_FILE:quadgrasp_contact>"
  "QG_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
  "MPLBACKEND=Agg")
set(_qg_contact_pytest ${QG_PYTHON} -m pytest -q -p no:cacheprovider)
foreach(_t contact_cli plot_fig9)
  add_test(NAME ${_t}_python
    COMMAND ${_qg_contact_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/src/contact/test/test_${_t}.py")
  set_tests_properties(${_t}_python PROPERTIES ENVIRONMENT "${_qg_contact_env}" TIMEOUT 600)
endforeach()
# The brute-force hull check is the slowest test: three shards that CTest can run in parallel.
foreach(_i 0 1 2)
  add_test(NAME stability_hull_python_${_i}
    COMMAND ${_qg_contact_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/src/contact/test/test_stability_hull.py")
  set_tests_properties(stability_hull_python_${_i} PROPERTIES
    ENVIRONMENT "${_qg_contact_env};QG_HULL_SHARD=${_i}/3" TIMEOUT 600)
endforeach()
set_target_properties(quadgrasp_contact PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/plugin/tools)
