# The service over real gRPC on loopback (in-process server, port 0).
marrt_add_test(service_test
  SRCS service_test.cc
  DEPS marrt_service marrt_synth
  LABELS service TIMEOUT 300)
