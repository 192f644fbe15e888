# Stage 11: the renderer (OSMesa offscreen GL + OpenCV captions/PNG), docs/method.md section 11.
# Included from plugin/CMakeLists.txt: paths are relative to plugin/.
#
# OSMesa: pkg-config `osmesa`, which links -lOSMesa only. Never link libGL / OpenGL::GL as
# well: OSMesa exports every gl* entry point itself, and a libGL first in the link order gives
# a NULL GL_VERSION and black images (TOOLCHAIN.md).
# OpenCV: Debian's component packages (core, imgproc, imgcodecs) ship no OpenCVConfig.cmake
# and no opencv4.pc, so the headers and libraries are found directly; a real OpenCV package
# config is used when there is one.
pkg_check_modules(QG_OSMESA REQUIRED osmesa)

find_package(OpenCV QUIET COMPONENTS core imgproc imgcodecs)
if(OpenCV_FOUND)
  set(QG_OPENCV_INCLUDE_DIRS ${OpenCV_INCLUDE_DIRS})
  set(QG_OPENCV_LIBRARIES opencv_core opencv_imgproc opencv_imgcodecs)
else()
  find_path(QG_OPENCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4
            DOC "OpenCV 4 headers (the folder holding opencv2/)")
  find_library(QG_OPENCV_CORE opencv_core)
  find_library(QG_OPENCV_IMGPROC opencv_imgproc)
  find_library(QG_OPENCV_IMGCODECS opencv_imgcodecs)
  if(NOT QG_OPENCV_INCLUDE_DIR OR NOT QG_OPENCV_CORE OR NOT QG_OPENCV_IMGPROC OR NOT QG_OPENCV_IMGCODECS)
    message(FATAL_ERROR "render: OpenCV core/imgproc/imgcodecs not found (Debian: apt-get install "
                        "libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev)")
  endif()
  set(QG_OPENCV_INCLUDE_DIRS ${QG_OPENCV_INCLUDE_DIR})
  set(QG_OPENCV_LIBRARIES ${QG_OPENCV_CORE} ${QG_OPENCV_IMGPROC} ${QG_OPENCV_IMGCODECS})
endif()

target_sources(quadgrasp PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR}/src/render/render.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/src/render/image_ops.cpp
)
# PRIVATE: the public header has no GL or OpenCV type; consumers need neither.
target_include_directories(quadgrasp PRIVATE ${QG_OSMESA_INCLUDE_DIRS} ${QG_OPENCV_INCLUDE_DIRS})
target_link_directories(quadgrasp PRIVATE ${QG_OSMESA_LIBRARY_DIRS})
target_link_libraries(quadgrasp PRIVATE ${QG_OSMESA_LIBRARIES} ${QG_OPENCV_LIBRARIES})

qg_unit_test(render_test src/render/test/render_test.cpp)
# The test decodes PNGs with OpenCV itself (not only through the library).
target_include_directories(render_test PRIVATE ${QG_OPENCV_INCLUDE_DIRS})
target_link_libraries(render_test PRIVATE ${QG_OPENCV_LIBRARIES})
set_tests_properties(render_test PROPERTIES TIMEOUT 300)

# quadgrasp_render: plan meshes and write cluster, grasp and contact-sheet PNGs.
add_executable(quadgrasp_render ${CMAKE_CURRENT_SOURCE_DIR}/tools/render_main.cpp)
target_link_libraries(quadgrasp_render PRIVATE quadgrasp)
target_compile_options(quadgrasp_render PRIVATE ${QG_WARNINGS})
target_compile_definitions(quadgrasp_render PRIVATE QG_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
set_target_properties(quadgrasp_render PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/plugin/tools)

# The command line, exit codes and files checked: a missing file and an unknown name refused
# with exit 2; a contact sheet by file and by bundled name, a real PNG of the sheet's size.
add_test(NAME render_cli
  COMMAND ${QG_PYTHON} -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python/test_render_cli.py")
set_tests_properties(render_cli PROPERTIES
  ENVIRONMENT "PYTHONDONTWRITEBYTECODE=1;QG_SOURCE_DIR=${PROJECT_SOURCE_DIR};QG_RENDER=$<TARGET_FILE:quadgrasp_render>"
  TIMEOUT 300)
