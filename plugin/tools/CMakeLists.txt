# Command-line tools: the approximation job (the README's main command until the orchestrator
# exists) and the benchmark.
add_executable(quadgrasp_approx approx_main.cpp json.cpp)
target_link_libraries(quadgrasp_approx PRIVATE quadgrasp)
target_compile_options(quadgrasp_approx PRIVATE ${QG_WARNINGS})

add_executable(quadgrasp_bench bench_main.cpp bench_plan.cpp bench_render.cpp json.cpp)
target_link_libraries(quadgrasp_bench PRIVATE quadgrasp quadgrasp_testing)
target_compile_options(quadgrasp_bench PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_approx PRIVATE QG_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
target_compile_definitions(quadgrasp_bench PRIVATE QG_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
