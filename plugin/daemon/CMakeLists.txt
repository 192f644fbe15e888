# quadgrasp_planner: the planner daemon (docs/plugin.md). It does not link the planner: it
# dlopens the plugin by path, as a Choreonoid-style host would.
include(GNUInstallDirs)
add_executable(quadgrasp_planner planner_daemon.cpp)
target_include_directories(quadgrasp_planner PRIVATE ${PROJECT_SOURCE_DIR}/plugin/include)
target_link_libraries(quadgrasp_planner PRIVATE quadgrasp_lcmtypes Threads::Threads ${CMAKE_DL_LIBS})
target_compile_options(quadgrasp_planner PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_planner PRIVATE
  QG_BUILD_PLUGIN="$<TARGET_FILE:quadgrasp>"
  QG_PLUGIN_FILE="$<TARGET_SONAME_FILE_NAME:quadgrasp>"
  QG_INSTALL_LIBDIR="${CMAKE_INSTALL_LIBDIR}")
add_dependencies(quadgrasp_planner quadgrasp)
set_target_properties(quadgrasp_planner PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/plugin/tools)

# Test fixtures: plugins the daemon must refuse (another API version; no entry point).
add_library(qg_fake_plugin_v99 MODULE test/fake_plugin.cpp)
target_include_directories(qg_fake_plugin_v99 PRIVATE ${PROJECT_SOURCE_DIR}/plugin/include)
target_compile_definitions(qg_fake_plugin_v99 PRIVATE QG_FAKE_VERSION=99)
add_library(qg_fake_plugin_none MODULE test/fake_plugin.cpp)
target_compile_definitions(qg_fake_plugin_none PRIVATE QG_FAKE_NO_ENTRY=1)
target_include_directories(qg_fake_plugin_none PRIVATE ${PROJECT_SOURCE_DIR}/plugin/include)
