# Stage 8: hand fit with NLopt (LN_COBYLA under clearance and stroke constraints).
target_sources(quadgrasp PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/handfit/handfit.cpp)
target_link_libraries(quadgrasp PRIVATE NLopt::nlopt)
qg_unit_test(handfit_test src/handfit/test/handfit_test.cpp)
