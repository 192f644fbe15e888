# Gripper model (models/gripper.json): loader, validation, the parts as boxes in G.
# JSON via Debian's nlohmann-json3-dev (header-only).
find_package(nlohmann_json 3 REQUIRED)
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/gripper/gripper.cpp)
target_link_libraries(quadgrasp PRIVATE nlohmann_json::nlohmann_json)

qg_unit_test(gripper_test src/gripper/test/gripper_test.cpp)
target_link_libraries(gripper_test PRIVATE nlohmann_json::nlohmann_json)
