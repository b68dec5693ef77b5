# Tests mirror the source tree; tools used by tests and the demo (marrt-synth, marrt-eval) live here too.
foreach(dir core synth eval ingest service e2e)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
