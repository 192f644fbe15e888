cmake_minimum_required(VERSION 3.20)
project(quadgrasp VERSION 0.1.0 LANGUAGES CXX)

# Release by default; warnings on for the project's own code only.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(QG_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wno-unused-parameter)
set(QG_PYTHON "python3" CACHE STRING "Python interpreter of the project's venv (for tests)")

find_package(PkgConfig REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(assimp REQUIRED)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
# FCL: plain target `fcl`; never its pkg-config (its cflags force -std=c++11, TOOLCHAIN.md).
find_package(fcl 0.7 REQUIRED)
find_package(NLopt REQUIRED)
# Convex hulls (the simulator's stand-in solid for open meshes): Debian libqhull-dev, reentrant C API.
find_package(Qhull REQUIRED)
# Mesh simplification (the simulator's collision mesh): Debian libmeshoptimizer-dev.
find_package(meshoptimizer REQUIRED)

enable_testing()

add_subdirectory(lcmtypes)
add_subdirectory(plugin)
add_subdirectory(tests)
add_subdirectory(sim)
