# The simulated executor (DESIGN.md section 4, issue 5): the ODE physics core as a library, its
# trial command line, and its tests. ODE via pkg-config (Debian: libode-dev, double precision).
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)
find_package(nlohmann_json 3.2 REQUIRED)

add_library(quadgrasp_sim STATIC
  src/physics_config.cpp
  src/pad_sampler.cpp
  src/collision_mesh.cpp
  src/trial.cpp
  src/scene_render.cpp
  src/executor.cpp
)
target_include_directories(quadgrasp_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(quadgrasp_sim PUBLIC quadgrasp PRIVATE PkgConfig::ODE nlohmann_json::nlohmann_json
                      meshoptimizer::meshoptimizer)
target_compile_options(quadgrasp_sim PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_sim PUBLIC
  QG_SIM_CONFIG_DIR="${CMAKE_CURRENT_SOURCE_DIR}/config")

add_executable(quadgrasp_sim_trial src/trial_main.cpp)
target_link_libraries(quadgrasp_sim_trial PRIVATE quadgrasp_sim nlohmann_json::nlohmann_json)
target_compile_options(quadgrasp_sim_trial PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_sim_trial PRIVATE QG_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
target_include_directories(quadgrasp_sim_trial PRIVATE ${PROJECT_SOURCE_DIR}/plugin/tools)  # object_input.hpp
set_target_properties(quadgrasp_sim_trial PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/sim)

function(qg_sim_test name)
  add_executable(${name} test/${name}.cpp)
  target_link_libraries(${name} PRIVATE quadgrasp_sim quadgrasp_testing GTest::gtest_main PkgConfig::ODE
                        nlohmann_json::nlohmann_json)
  target_compile_options(${name} PRIVATE ${QG_WARNINGS})
  target_compile_definitions(${name} PRIVATE QG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME sim_${name} COMMAND ${name})
  set_tests_properties(sim_${name} PROPERTIES TIMEOUT 300 LABELS sim)
endfunction()

qg_sim_test(physics_config_test)
qg_sim_test(mass_properties_test)
qg_sim_test(collision_mesh_test)
qg_sim_test(pad_sampler_test)
qg_sim_test(sanity_test)
qg_sim_test(paper_test)
qg_sim_test(executor_test)
qg_sim_test(lift_check_test)

# The command line's bad-input contract (exit 2, one-line errors).
add_test(NAME sim_trial_cli_bad_input
  COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:quadgrasp_sim_trial> -DSRC=${PROJECT_SOURCE_DIR}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/test/cli_bad_input.cmake)
set_tests_properties(sim_trial_cli_bad_input PROPERTIES LABELS sim TIMEOUT 120)

# The simulated executor on the bus (docs/executor.md): quadgrasp_sim.
# (The target is quadgrasp_sim_daemon because the library is quadgrasp_sim; the file is quadgrasp_sim.)
add_executable(quadgrasp_sim_daemon daemon/sim_daemon.cpp)
target_link_libraries(quadgrasp_sim_daemon PRIVATE quadgrasp_sim quadgrasp_lcmtypes Threads::Threads)
target_compile_options(quadgrasp_sim_daemon PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_sim_daemon PRIVATE QG_VERSION_STRING="${PROJECT_VERSION}")
set_target_properties(quadgrasp_sim_daemon PROPERTIES OUTPUT_NAME quadgrasp_sim
                      RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/sim)
qg_sim_test(tilt_test)
