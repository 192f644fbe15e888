# Stage 9, reach: PA10-7C description (models/pa10.json), forward kinematics, IK with limits.
# nlohmann_json (Debian: nlohmann-json3-dev) reads the arm file; header-only, kept private.
find_package(nlohmann_json 3.2 REQUIRED)
target_sources(quadgrasp PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/src/reach/pa10.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/reach/ik.cpp
)
target_link_libraries(quadgrasp PRIVATE nlohmann_json::nlohmann_json)

qg_unit_test(reach_test ${CMAKE_CURRENT_SOURCE_DIR}/src/reach/test/reach_test.cpp)
target_link_libraries(reach_test PRIVATE nlohmann_json::nlohmann_json)
