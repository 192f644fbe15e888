# Stage 10: the planner (PlanRequest -> PlanResult), clustering cached per mesh hash.
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/planner/planner.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/planner/phases.cpp)
qg_unit_test(planner_test src/planner/test/planner_test.cpp)
# The phases of Planner::plan on their own (planner/phases.hpp, private: not installed).
qg_unit_test(planner_phases_test src/planner/test/phases_test.cpp)

add_executable(quadgrasp_plan ${CMAKE_CURRENT_SOURCE_DIR}/tools/plan_main.cpp ${CMAKE_CURRENT_SOURCE_DIR}/tools/json.cpp)
find_package(nlohmann_json 3.2 REQUIRED)  # the bundled objects' manifest (their masses)
target_link_libraries(quadgrasp_plan PRIVATE quadgrasp nlohmann_json::nlohmann_json)
target_compile_options(quadgrasp_plan PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_plan PRIVATE QG_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

# The planner on the bundled objects, through the real command line.
add_test(NAME plan_models
  COMMAND ${QG_PYTHON} -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python/test_plan_models.py")
set_tests_properties(plan_models PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLAN=$<TARGET_FILE:quadgrasp_plan>"
  TIMEOUT 600)
# The planner on the real-object suite (models/real, 27 third-party meshes) as a user plans it.
add_test(NAME plan_real_objects
  COMMAND ${QG_PYTHON} -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python/test_real_objects.py")
set_tests_properties(plan_real_objects PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLAN=$<TARGET_FILE:quadgrasp_plan>"
  TIMEOUT 900)
# The tools sit together in build/plugin/tools/.
set_target_properties(quadgrasp_plan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/plugin/tools)

# Pictures of the best convex and best constriction grasps (scripts/render_grasps.py).
add_test(NAME render_grasps
  COMMAND ${QG_PYTHON} -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python/test_render_grasps.py")
set_tests_properties(render_grasps PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;MPLBACKEND=Agg;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_PLAN=$<TARGET_FILE:quadgrasp_plan>"
  TIMEOUT 300)
