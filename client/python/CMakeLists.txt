# The Python client (client/python/marrt): its sources and the messages and stubs generated from
# proto/ (protoc's Python output and gRPC's grpc_python_plugin, both from Debian) are laid out as
# one importable package under <build>/python — PYTHONPATH=<build>/python python3 -m marrt.track.
# The interpreter is Debian's (/usr/bin/python3: python3-grpcio and the rest are its packages).
find_program(MARRT_GRPC_PYTHON_PLUGIN grpc_python_plugin)
find_program(MARRT_PYTHON3 python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT MARRT_GRPC_PYTHON_PLUGIN OR NOT MARRT_PYTHON3)
  message(WARNING "the Python client is not built: grpc_python_plugin (protobuf-compiler-grpc) or /usr/bin/python3 "
                  "is missing (deploy/install-deps.sh installs both)")
  return()
endif()

set(py_root ${PROJECT_BINARY_DIR}/python)
set(py_gen ${py_root}/marrt/v1/marrt_pb2.py ${py_root}/marrt/v1/marrt_pb2_grpc.py ${py_root}/marrt/v1/__init__.py)
add_custom_command(
  OUTPUT ${py_gen}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${py_root}/marrt/v1
  COMMAND protobuf::protoc --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${py_root}
          --grpc_python_out=${py_root} --plugin=protoc-gen-grpc_python=${MARRT_GRPC_PYTHON_PLUGIN}
          marrt/v1/marrt.proto
  COMMAND ${CMAKE_COMMAND} -E touch ${py_root}/marrt/v1/__init__.py
  DEPENDS ${PROJECT_SOURCE_DIR}/proto/marrt/v1/marrt.proto protobuf::protoc
  COMMENT "protoc marrt/v1/marrt.proto (Python)")

file(GLOB py_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/marrt/*.py)
set(py_copied)
foreach(source ${py_sources})
  get_filename_component(name ${source} NAME)
  add_custom_command(
    OUTPUT ${py_root}/marrt/${name}
    COMMAND ${CMAKE_COMMAND} -E copy ${source} ${py_root}/marrt/${name}
    DEPENDS ${source})
  list(APPEND py_copied ${py_root}/marrt/${name})
endforeach()
add_custom_target(marrt_python ALL DEPENDS ${py_gen} ${py_copied})

# pytest against a live marrt-server (tests/: a rendered sequence, ground truth through
# marrt-eval). Skipped with a message where pytest or grpcio is not installed.
if(MARRT_BUILD_TESTS)
  add_test(NAME PythonClient.Pytest
           COMMAND ${MARRT_PYTHON3} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(PythonClient.Pytest PROPERTIES
      LABELS e2e TIMEOUT 600 SKIP_RETURN_CODE 77
      ENVIRONMENT "PYTHONPATH=${py_root};MARRT_BIN=${PROJECT_BINARY_DIR}/bin")
  add_dependencies(marrt_python marrt-server marrt-synth marrt-eval)
  if(NOT TARGET marrt_tests_e2e)
    add_custom_target(marrt_tests_e2e)
  endif()
  add_dependencies(marrt_tests_e2e marrt_python)
endif()
