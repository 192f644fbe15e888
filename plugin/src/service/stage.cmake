# The planner as a service on bus messages (PlannerService) and the plugin's C entry point
# (plugin/include/quadgrasp/plugin.h, docs/plugin.md). Included from plugin/CMakeLists.txt.
target_sources(quadgrasp PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/src/service/service.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/service/bundled.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/service/snapshot_render.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/service/plugin_api.cpp
)
target_include_directories(quadgrasp PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(quadgrasp PUBLIC quadgrasp_lcmtypes)
target_compile_definitions(quadgrasp PRIVATE QG_VERSION_STRING="${PROJECT_VERSION}")

qg_unit_test(service_test src/service/test/service_test.cpp)
target_compile_definitions(service_test PRIVATE QG_VERSION_STRING="${PROJECT_VERSION}")

# The same mesh, the same plan: file, inline float32, OBJ and STL re-exports (issue 14).
qg_unit_test(same_plan_test src/service/test/same_plan_test.cpp)
set_tests_properties(same_plan_test PROPERTIES TIMEOUT 300)
