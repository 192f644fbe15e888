# A tiny project that uses an installed quadgrasp (tests/consumer/run_consumer_test.sh):
# find_package, the C++ API, and the C entry point through dlopen.
cmake_minimum_required(VERSION 3.20)
project(quadgrasp_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(quadgrasp 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE quadgrasp::quadgrasp ${CMAKE_DL_LIBS})
target_compile_definitions(consumer PRIVATE
  QG_MODELS="${quadgrasp_MODELS_DIR}"
  QG_PLUGIN="$<TARGET_FILE:quadgrasp::quadgrasp>")
