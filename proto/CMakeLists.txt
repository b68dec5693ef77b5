# The wire contract, compiled once into marrt_proto (messages + gRPC stubs). Only the service,
# the client and their tests link it; the pipeline core never does.
set(MARRT_PROTOS marrt/v1/marrt.proto grpc/health/v1/health.proto)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${gen_dir})
get_target_property(grpc_cpp_plugin gRPC::grpc_cpp_plugin LOCATION)

set(gen_srcs)
foreach(proto ${MARRT_PROTOS})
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

# Generated code is compiled without the project's warning flags.
add_library(marrt_proto STATIC ${gen_srcs})
target_include_directories(marrt_proto SYSTEM PUBLIC ${gen_dir})
target_link_libraries(marrt_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
