# libquadgrasp: the planner library, one stage per folder under src/ (DESIGN.md section 3).
add_library(quadgrasp SHARED
  src/mesh/mesh.cpp
  src/mesh/properties.cpp
  src/mesh/solid.cpp
  src/mesh/import.cpp
  src/quadric/moments.cpp
  src/quadric/fit.cpp
  src/quadric/classify.cpp
  src/clustering/cluster.cpp
  src/clustering/approximate.cpp
)
target_include_directories(quadgrasp PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src>)
target_link_libraries(quadgrasp PUBLIC Eigen3::Eigen PRIVATE assimp::assimp Qhull::qhull_r ${CMAKE_DL_LIBS})
target_compile_options(quadgrasp PRIVATE ${QG_WARNINGS})
set_target_properties(quadgrasp PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)

# The mesh import helper (mesh.hpp import_isolated): beside the library in the build tree, in
# libexec/quadgrasp/ when installed; assimp runs in it, so that a crash on a hostile file takes
# down only the helper.
add_executable(quadgrasp_mesh_import tools/mesh_import_main.cpp)
target_link_libraries(quadgrasp_mesh_import PRIVATE quadgrasp)
target_compile_options(quadgrasp_mesh_import PRIVATE ${QG_WARNINGS})
set_target_properties(quadgrasp_mesh_import PROPERTIES RUNTIME_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:quadgrasp>
                      INSTALL_RPATH "$ORIGIN/../../lib")

# Analytic test shapes for the unit tests and the benchmark (not installed).
add_library(quadgrasp_testing STATIC src/testing/shapes.cpp)
target_link_libraries(quadgrasp_testing PUBLIC quadgrasp)
target_compile_options(quadgrasp_testing PRIVATE ${QG_WARNINGS})

# Unit tests live beside each stage: src/<stage>/test/<name>_test.cpp.
function(qg_unit_test name src)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE quadgrasp quadgrasp_testing GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${QG_WARNINGS})
  target_compile_definitions(${name} PRIVATE QG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

qg_unit_test(mesh_test src/mesh/test/mesh_test.cpp)
qg_unit_test(mesh_properties_test src/mesh/test/properties_test.cpp)
qg_unit_test(fit_test src/quadric/test/fit_test.cpp)
qg_unit_test(classify_test src/quadric/test/classify_test.cpp)
qg_unit_test(cluster_test src/clustering/test/cluster_test.cpp)

# Stages 4-10 (issue 3): each stage folder owns a stage.cmake that adds its sources to the
# library (target_sources), its links, and its unit tests.
foreach(stage surfaces candidates gripper collision contact handfit reach planner render service)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/src/${stage}/stage.cmake)
    include(${CMAKE_CURRENT_SOURCE_DIR}/src/${stage}/stage.cmake)
  endif()
endforeach()

add_subdirectory(tools)
add_subdirectory(daemon)
include(install.cmake)
