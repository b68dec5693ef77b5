cmake_minimum_required(VERSION 3.22)
project(marrt VERSION 0.1.0 LANGUAGES C CXX)

# marrt: markerless augmented reality in real time, as a gRPC streaming service.
# Layout and dependency rule: see README.md ("Architecture").

option(MARRT_BUILD_TESTS "Build the unit, service and end-to-end tests" ON)
option(MARRT_BUILD_BENCHMARKS "Build marrt-bench and the Google Benchmark kernels" ON)
option(MARRT_WERROR "Treat compiler warnings as errors (on in CI)" OFF)
option(MARRT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer (deploy/sanitize.sh asan)" OFF)
option(MARRT_TSAN "Build with ThreadSanitizer (deploy/sanitize.sh tsan)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # for clang-tidy (deploy/lint-tidy.sh)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(MarrtHelpers)

find_package(Threads REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc imgcodecs video videoio calib3d features2d aruco highgui)
find_package(glog REQUIRED)
find_package(Ceres 2.1 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EGL REQUIRED IMPORTED_TARGET egl)
pkg_check_modules(GLES REQUIRED IMPORTED_TARGET glesv2)
pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)
find_package(yaml-cpp REQUIRED)

# The fuzz targets and the ASan + UBSan test run share one tree (build-fuzz/, deploy/fuzz.sh and
# deploy/sanitize.sh asan): tests link the coverage-instrumented code without libFuzzer (the
# sanitizer runtime's hooks are no-ops).
option(MARRT_FUZZ "Build the libFuzzer targets (tests/fuzz; clang, AddressSanitizer + UBSan)" OFF)
if(MARRT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MARRT_FUZZ needs clang (deploy/fuzz.sh sets CMAKE_CXX_COMPILER=clang++-14)")
  endif()
  add_compile_options(-fsanitize=address,undefined,fuzzer-no-link -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

if(MARRT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(MARRT_TSAN)
  if(MARRT_SANITIZE OR MARRT_FUZZ)
    message(FATAL_ERROR "MARRT_TSAN cannot be combined with MARRT_SANITIZE or MARRT_FUZZ")
  endif()
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

if(MARRT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()

# --version of every binary: the project version and the git revision at configure time.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                OUTPUT_VARIABLE MARRT_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE git_result)
if(NOT git_result EQUAL 0 OR MARRT_GIT_REVISION STREQUAL "")
  set(MARRT_GIT_REVISION "unknown")
endif()
configure_file(cmake/version.cc.in ${PROJECT_BINARY_DIR}/generated/version.cc @ONLY)
marrt_add_library(marrt_version SRCS ${PROJECT_BINARY_DIR}/generated/version.cc)

add_subdirectory(proto)
add_subdirectory(media)
add_subdirectory(server)
add_subdirectory(tools)
add_subdirectory(client)
# Tests and benchmarks (marrt_add_test builds nothing without MARRT_BUILD_TESTS).
add_subdirectory(tests)
if(MARRT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
