# The wire contract, compiled once into marrt_proto (messages + gRPC stubs). Only the service,
# the client and their tests link it; the pipeline core never does.
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)

# marrt_compile_protos(<target> <proto>...): generated messages + stubs as a static library,
# compiled without the project's warning flags.
function(marrt_compile_protos target)
  set(gen_srcs)
  foreach(proto ${ARGN})
    string(REGEX REPLACE "\\.proto$" "" stem ${proto})
    set(outs ${gen_dir}/${stem}.pb.cc ${gen_dir}/${stem}.pb.h ${gen_dir}/${stem}.grpc.pb.cc ${gen_dir}/${stem}.grpc.pb.h)
    add_custom_command(
      OUTPUT ${outs}
      COMMAND protobuf::protoc
      ARGS --proto_path=${CMAKE_CURRENT_SOURCE_DIR} --cpp_out=${gen_dir} --grpc_out=${gen_dir}
           --plugin=protoc-gen-grpc=${grpc_cpp_plugin} ${CMAKE_CURRENT_SOURCE_DIR}/${proto}
      DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto} protobuf::protoc
      COMMENT "protoc ${proto}")
    list(APPEND gen_srcs ${outs})
  endforeach()
  add_library(${target} STATIC ${gen_srcs})
  target_include_directories(${target} SYSTEM PUBLIC ${gen_dir})
  target_link_libraries(${target} PUBLIC protobuf::libprotobuf gRPC::grpc++)
endfunction()

marrt_compile_protos(marrt_proto marrt/v1/marrt.proto grpc/health/v1/health.proto)
# Tests only: the server links gRPC's own compiled copy of these messages.
marrt_compile_protos(marrt_reflection_proto grpc/reflection/v1alpha/reflection.proto)
