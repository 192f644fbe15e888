# Stage 4: bounded surfaces, common cutting planes, ellipse and constriction checks.
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/surfaces/surfaces.cpp
                                ${CMAKE_CURRENT_SOURCE_DIR}/src/surfaces/planar.cpp
                                ${CMAKE_CURRENT_SOURCE_DIR}/src/surfaces/profile.cpp)
qg_unit_test(surfaces_test src/surfaces/test/surfaces_test.cpp)
qg_unit_test(planar_test src/surfaces/test/planar_test.cpp)
qg_unit_test(profile_test src/surfaces/test/profile_test.cpp)
