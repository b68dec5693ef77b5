# End-to-end tests: marrt-server and marrt-client as processes over loopback gRPC.
marrt_add_library(marrt_test_child_process SRCS child_process.cc)

marrt_add_test(e2e_test
  SRCS e2e_test.cc
  DEPS marrt_test_child_process marrt_test_certificates marrt_proto marrt_reflection_proto marrt_eval marrt_synth marrt_core_register marrt_core_util opencv_imgcodecs
  LABELS e2e TIMEOUT 600)
# The tests run the built executables.
if(TARGET e2e_test)
  add_dependencies(e2e_test marrt-server marrt-client marrt-synth marrt-eval)
endif()
