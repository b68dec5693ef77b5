# Tests mirror the source tree (tools/ included: synth, eval); bench holds marrt-bench.
foreach(dir support core synth eval media client service e2e bench)
  if(dir STREQUAL "bench" AND NOT MARRT_BUILD_BENCHMARKS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

# The deployment (deploy/tests): two servers behind nginx running deploy/compose/nginx.conf
# (session affinity, a drain moving a client), and the Kubernetes and compose manifests checked
# against the server they deploy. Skipped (77) without grpcio or PyYAML.
if(MARRT_BUILD_TESTS AND MARRT_PYTHON3)
  add_test(NAME Deploy.Pytest
           COMMAND ${MARRT_PYTHON3} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/deploy/tests)
  set_tests_properties(Deploy.Pytest PROPERTIES
      LABELS e2e TIMEOUT 300 SKIP_RETURN_CODE 77
      ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;MARRT_BIN=${PROJECT_BINARY_DIR}/bin")
endif()
