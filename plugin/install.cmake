# `cmake --install BUILD --prefix P` gives a CMake package: find_package(quadgrasp) ->
#   quadgrasp::quadgrasp   the planner library (C++ API: #include "planner/planner.hpp",
#                          "service/service.hpp", ...; C entry point: <quadgrasp/plugin.h>)
#   quadgrasp::lcmtypes    the generated message headers (<quadgrasp/grasp_plan.hpp>) and
#                          <qgbus.hpp>; needs LCM (pkg-config lcm), found by the config file
# plus bin/quadgrasp_planner (the daemon; it finds ../lib/libquadgrasp.so.0 itself) and the
# bundled models, gripper and arm files under share/quadgrasp/models. docs/plugin.md.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(QG_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/quadgrasp)

target_include_directories(quadgrasp PUBLIC
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/quadgrasp>)
target_include_directories(quadgrasp_lcmtypes INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(quadgrasp_lcmtypes PROPERTIES EXPORT_NAME lcmtypes)

install(TARGETS quadgrasp quadgrasp_lcmtypes EXPORT quadgraspTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS quadgrasp_planner RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS quadgrasp_mesh_import RUNTIME DESTINATION ${CMAKE_INSTALL_LIBEXECDIR}/quadgrasp)

# Headers: the stages' headers keep their folder layout under include/quadgrasp/ (so
# "planner/planner.hpp" works), the C entry point is <quadgrasp/plugin.h>, the generated message
# headers are <quadgrasp/TYPE.hpp>, and <qgbus.hpp>. The test-only shapes are not installed.
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/src/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quadgrasp
  FILES_MATCHING PATTERN "*.hpp" PATTERN "*.inc"
  PATTERN "test" EXCLUDE PATTERN "testing" EXCLUDE PATTERN "image_ops.hpp" EXCLUDE
  PATTERN "phases.hpp" EXCLUDE)
install(FILES ${CMAKE_CURRENT_SOURCE_DIR}/include/quadgrasp/plugin.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quadgrasp)
install(DIRECTORY ${QG_LCMTYPES_CPP_DIR}/quadgrasp/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/quadgrasp
  FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_SOURCE_DIR}/lcmtypes/include/qgbus.hpp ${PROJECT_SOURCE_DIR}/lcmtypes/include/qgbus_process.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lcmtypes/ DESTINATION ${CMAKE_INSTALL_DATADIR}/quadgrasp/lcmtypes
  FILES_MATCHING PATTERN "*.lcm")
install(FILES ${PROJECT_SOURCE_DIR}/models/gripper.json ${PROJECT_SOURCE_DIR}/models/pa10.json
  DESTINATION ${CMAKE_INSTALL_DATADIR}/quadgrasp/models)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/objects DESTINATION ${CMAKE_INSTALL_DATADIR}/quadgrasp/models)

install(EXPORT quadgraspTargets NAMESPACE quadgrasp:: DESTINATION ${QG_INSTALL_CMAKEDIR})
configure_package_config_file(${CMAKE_CURRENT_SOURCE_DIR}/quadgrasp-config.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/quadgrasp-config.cmake INSTALL_DESTINATION ${QG_INSTALL_CMAKEDIR}
  PATH_VARS CMAKE_INSTALL_DATADIR CMAKE_INSTALL_BINDIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/quadgrasp-config-version.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/quadgrasp-config.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/quadgrasp-config-version.cmake
        DESTINATION ${QG_INSTALL_CMAKEDIR})
