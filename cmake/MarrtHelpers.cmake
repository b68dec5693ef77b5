# One way to declare a library, an executable and a test, used by every CMakeLists.txt here.
#
#   marrt_add_library(name SRCS a.cc b.cc DEPS dep1 dep2)
#   marrt_add_executable(name SRCS main.cc DEPS lib)
#   marrt_add_test(name SRCS a_test.cc DEPS lib [LABELS unit|threads|service|e2e|realdata] [TIMEOUT s])
#   One label a test (gtest_discover_tests cannot pass a list of them): threads marks the unit
#   tests of the worker-thread classes, which deploy/sanitize.sh runs with the service tests.
#
# Includes are rooted at the repository ("server/core/util/rigid3.h").

function(marrt_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor
                                           -Wno-deprecated-enum-enum-conversion)
  if(MARRT_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

function(marrt_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS})
  marrt_set_warnings(${name})
endfunction()

function(marrt_add_executable name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS})
  marrt_set_warnings(${name})
endfunction()

function(marrt_add_test name)
  if(NOT MARRT_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(ARG "" "TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  add_executable(${name} ${ARG_SRCS})
  if(MARRT_TSAN)
    target_sources(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests/support/tsan_serial_opencv.cc)
    target_link_libraries(${name} PRIVATE opencv_core)
  endif()
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
      MARRT_SOURCE_DIR="${PROJECT_SOURCE_DIR}" MARRT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  marrt_set_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_MODE PRE_TEST
      PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT})
  # marrt_tests_<label> builds just the tests of a label (deploy/sanitize.sh builds only those).
  foreach(label ${ARG_LABELS})
    if(NOT TARGET marrt_tests_${label})
      add_custom_target(marrt_tests_${label})
    endif()
    add_dependencies(marrt_tests_${label} ${name})
  endforeach()
endfunction()
