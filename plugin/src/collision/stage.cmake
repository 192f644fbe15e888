# Stage 6, collision: the gripper's boxes against the object (FCL BVH) and the support plane.
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/collision/collision.cpp)
target_link_libraries(quadgrasp PRIVATE fcl)

qg_unit_test(collision_test src/collision/test/collision_test.cpp)

# Timing loop (not a test; tests never assert wall-clock times): ninja collision_bench.
add_executable(collision_bench EXCLUDE_FROM_ALL src/collision/test/collision_bench.cpp)
target_link_libraries(collision_bench PRIVATE quadgrasp quadgrasp_testing)
target_compile_options(collision_bench PRIVATE ${QG_WARNINGS})
target_compile_definitions(collision_bench PRIVATE QG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
