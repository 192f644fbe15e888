# Stage 5: grasp candidates per surface type (paper section IV).
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/candidates/candidates.cpp)
qg_unit_test(candidates_test src/candidates/test/candidates_test.cpp)
