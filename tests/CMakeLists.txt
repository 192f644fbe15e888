# Cross-process tests over the private bus, and the round-trip tests of the message types.
#
#   lcmtypes_roundtrip_test   C++ gtest: every type encode -> decode, truncation, fingerprints
#   lcmtypes_python           pytest tests/python/test_lcmtypes.py (same in Python, memq://)
#   bus_crossprocess          pytest tests/python/test_bus_crossprocess.py, run INSIDE
#                             scripts/privbus: C++ <-> Python over UDP multicast, privbus isolation
#
# The Python tests get PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR} (generated `quadgrasp` + `qgbus`)
# and QG_BUS_PROBE=<path of qg_bus_probe>.

set(QG_TESTS_COMMON "${CMAKE_CURRENT_SOURCE_DIR}/common")

add_executable(lcmtypes_roundtrip_test cpp/lcmtypes_roundtrip_test.cpp)
target_include_directories(lcmtypes_roundtrip_test PRIVATE "${QG_TESTS_COMMON}")
target_link_libraries(lcmtypes_roundtrip_test PRIVATE quadgrasp_lcmtypes GTest::gtest_main)
target_compile_options(lcmtypes_roundtrip_test PRIVATE ${QG_WARNINGS})
add_test(NAME lcmtypes_roundtrip_test COMMAND lcmtypes_roundtrip_test)

# The mutation fuzzer of the readers of hostile input (config files, bus messages); the mesh
# import is fuzzed by hostile_meshes. scripts/fuzz runs it longer.
add_executable(qg_fuzz_readers cpp/fuzz_readers.cpp)
target_include_directories(qg_fuzz_readers PRIVATE "${QG_TESTS_COMMON}")
target_link_libraries(qg_fuzz_readers PRIVATE quadgrasp quadgrasp_sim quadgrasp_lcmtypes)
target_compile_options(qg_fuzz_readers PRIVATE ${QG_WARNINGS})
target_compile_definitions(qg_fuzz_readers PRIVATE QG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_test(NAME fuzz_readers COMMAND qg_fuzz_readers 3 1 WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
set_tests_properties(fuzz_readers PROPERTIES TIMEOUT 300)

# The bus probe (publisher / echo peer), built with the normal build.
add_executable(qg_bus_probe bus/qg_bus_probe.cpp)
target_include_directories(qg_bus_probe PRIVATE "${QG_TESTS_COMMON}")
target_link_libraries(qg_bus_probe PRIVATE quadgrasp_lcmtypes)
target_compile_options(qg_bus_probe PRIVATE ${QG_WARNINGS})

set(_qg_py_env
  "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}"
  "PYTHONDONTWRITEBYTECODE=1"
  "QG_BUS_PROBE=$<TARGET_FILE:qg_bus_probe>"
  "QG_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
set(_qg_pytest ${QG_PYTHON} -m pytest -q -p no:cacheprovider)

add_test(NAME lcmtypes_python
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_lcmtypes.py")
set_tests_properties(lcmtypes_python PROPERTIES ENVIRONMENT "${_qg_py_env}" TIMEOUT 60)

add_test(NAME bus_crossprocess
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_bus_crossprocess.py")
set_tests_properties(bus_crossprocess PROPERTIES ENVIRONMENT "${_qg_py_env}" TIMEOUT 120)

# The bundled models: closed, manifold, sizes and constrictions as the manifest says, and the
# generator reproduces the committed files byte for byte.
# The generated straight-line code of the quadric stage (.inc) is what its generator writes now.
add_test(NAME generated_code_current
  COMMAND ${QG_PYTHON} "${PROJECT_SOURCE_DIR}/scripts/gen_moments_shift.py" --check)

# The docs' tables (planning.md, real_objects.md) state what the current build does.
add_test(NAME docs_current
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_docs_current.py")
set_tests_properties(docs_current PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 600)

# Hostile mesh files (mutated, truncated, absurd headers) through the tools: clean errors, no
# crash (the import runs in the helper quadgrasp_mesh_import).
add_test(NAME hostile_meshes
  COMMAND ${_qg_pytest} -s "${CMAKE_CURRENT_SOURCE_DIR}/python/test_hostile_meshes.py")
set_tests_properties(hostile_meshes PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 900)

# The trial-script loader on hostile YAML: ScriptError (file:line: field: what), no traceback.
add_test(NAME script_fuzz
  COMMAND ${_qg_pytest} -s "${CMAKE_CURRENT_SOURCE_DIR}/python/test_script_fuzz.py")
set_tests_properties(script_fuzz PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1"
  TIMEOUT 300)

# scripts/bench --quick as users run it: the table, the merged JSON (mechanism only; no speed
# assertion). About 45 s.
add_test(NAME bench_quick
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_bench_cli.py")
set_tests_properties(bench_quick PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 900 RUN_SERIAL TRUE)

add_test(NAME models_python
  COMMAND ${_qg_pytest} "${PROJECT_SOURCE_DIR}/models/test_models.py")
set_tests_properties(models_python PROPERTIES ENVIRONMENT "${_qg_py_env}" TIMEOUT 300)

# The approximation of the bundled objects gives the expected surface types (real CLI, real models).
add_test(NAME models_approximation
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_models_approximation.py")
set_tests_properties(models_approximation PROPERTIES
  ENVIRONMENT "${_qg_py_env};QG_APPROX=$<TARGET_FILE:quadgrasp_approx>" TIMEOUT 300)

# The main job's command line: errors, exit codes, JSON and PLY output.
add_test(NAME approx_cli
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_approx_cli.py")
set_tests_properties(approx_cli PROPERTIES
  ENVIRONMENT "${_qg_py_env};QG_APPROX=$<TARGET_FILE:quadgrasp_approx>" TIMEOUT 300)

# The main job's pictures (scripts/render_clusters.py).
add_test(NAME render_clusters
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_render_clusters.py")
set_tests_properties(render_clusters PROPERTIES
  ENVIRONMENT "${_qg_py_env};QG_APPROX=$<TARGET_FILE:quadgrasp_approx>;MPLBACKEND=Agg" TIMEOUT 300)

# The planner daemon on the private bus: load/plan/snapshot through the Python client, a bus
# log, hostile input, kill -9 and restart, clean shutdown, channel prefixes, plugin versions.
add_test(NAME planner_bus
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_planner_bus.py")
set_tests_properties(planner_bus PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLANNER=$<TARGET_FILE:quadgrasp_planner>;QG_FAKE_PLUGIN_V99=$<TARGET_FILE:qg_fake_plugin_v99>;QG_FAKE_PLUGIN_NONE=$<TARGET_FILE:qg_fake_plugin_none>"
  TIMEOUT 300)

# The simulator daemon on the private bus: a planned grasp executed through the Python client
# (phases, arm_state stream, snapshots), determinism, hostile input, queue/refusal, repeats and
# duplicates, kill -9 and restart, SIGTERM with a queue, the multicast guard.
add_test(NAME sim_bus
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_sim_bus.py")
set_tests_properties(sim_bus PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLANNER=$<TARGET_FILE:quadgrasp_planner>;QG_SIM=$<TARGET_FILE:quadgrasp_sim_daemon>"
  TIMEOUT 300)

# `cmake --install` gives a package: a tiny consumer project builds against the install tree.
add_test(NAME install_consumer
  COMMAND "${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.sh" "${PROJECT_BINARY_DIR}")
set_tests_properties(install_consumer PROPERTIES TIMEOUT 600)

# The executor contract (docs/executor.md) against the simulator and a fake driver: the same
# client code and assertions pass with either (the swap point for real drivers).
add_test(NAME executor_contract
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_executor_contract.py")
set_tests_properties(executor_contract PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_SIM=$<TARGET_FILE:quadgrasp_sim_daemon>"
  TIMEOUT 300)

# The orchestrator end to end on the private bus: the quadgrasp command with its own planner and
# simulator (a two-object run, bad scripts, kill -9 of the simulator, --resume, the fake driver).
add_test(NAME orchestrator
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_orchestrator.py")
set_tests_properties(orchestrator PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 600)

# The simulator on meshes as users bring them, through the orchestrator on the private bus: open,
# single-sided, inconsistently wound, multi-shell and 46k-triangle meshes on one simulator
# process; a trial script's gripper reaching both processes (issue 15).
add_test(NAME sim_real_meshes
  COMMAND "${PROJECT_SOURCE_DIR}/scripts/privbus" --
          ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_sim_real_meshes.py")
set_tests_properties(sim_real_meshes PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 600)

# The run report (orchestrator/qgorch/report.py) on synthetic run folders: load_run (truncated
# last line), report.html's links, the plots' Spearman rho, the paper check, the empty run, and a
# headless Chromium screenshot of the page (/usr/bin/chromium, installed by scripts/setup).
add_test(NAME orchestrator_report
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_report.py")
set_tests_properties(orchestrator_report PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};MPLBACKEND=Agg"
  TIMEOUT 300)

# The quadgrasp command from outside a private bus (it makes its own): Ctrl-C stops it cleanly.
add_test(NAME orchestrator_outside
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_orchestrator_outside.py")
set_tests_properties(orchestrator_outside PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_BUILD_DIR=${PROJECT_BINARY_DIR}"
  TIMEOUT 300)

# Real input everywhere (issue 14): bundled names, manifests' scale/up/mass, --up and up:, --scale
# auto's message, on quadgrasp_plan, quadgrasp_sim_trial and the trial script.
add_test(NAME real_input
  COMMAND ${_qg_pytest} "${CMAKE_CURRENT_SOURCE_DIR}/python/test_real_input.py")
set_tests_properties(real_input PROPERTIES
  ENVIRONMENT "PYTHONPATH=${QG_LCMTYPES_PYTHON_DIR}:${PROJECT_SOURCE_DIR}/orchestrator;PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLAN=$<TARGET_FILE:quadgrasp_plan>;QG_SIM_TRIAL=$<TARGET_FILE:quadgrasp_sim_trial>"
  TIMEOUT 600)
