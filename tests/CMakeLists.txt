# Tests mirror the source tree (tools/ included: synth, eval); bench holds marrt-bench.
foreach(dir support core synth eval media client service e2e bench)
  if(dir STREQUAL "bench" AND NOT MARRT_BUILD_BENCHMARKS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
