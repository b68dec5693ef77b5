# The service over real gRPC on loopback (in-process server, port 0).
# Admission by CPU load: the meter, the verdict, and a real server refusing past its load.
marrt_add_test(capacity_guard_test
  SRCS capacity_guard_test.cc
  DEPS marrt_service marrt_test_loopback_service
  LABELS service TIMEOUT 60)

# Behind a balancer: the session affinity header, and the drain notice on shutdown.
marrt_add_test(scale_out_test
  SRCS scale_out_test.cc
  DEPS marrt_service marrt_test_loopback_service
  LABELS service TIMEOUT 60)

marrt_add_test(service_test
  SRCS service_test.cc
  DEPS marrt_service marrt_synth
  LABELS service TIMEOUT 300)

# The service's edge: TLS, tokens, limits, idle streams, the Ingest policy (real gRPC, loopback).
marrt_add_test(edge_test
  SRCS edge_test.cc
  DEPS marrt_service marrt_test_certificates opencv_imgcodecs
  LABELS service TIMEOUT 300)

marrt_add_test(rate_limiter_test SRCS rate_limiter_test.cc LABELS unit TIMEOUT 30)

marrt_add_test(server_config_test SRCS server_config_test.cc DEPS marrt_service LABELS unit TIMEOUT 30)

# The bounded response queue: what goes first when a client stops reading; map deltas survive.
marrt_add_test(response_outbox_test SRCS response_outbox_test.cc DEPS marrt_service LABELS unit TIMEOUT 30)

# The tracking pool every session's frames run on: turns, spread, size.
marrt_add_test(tracking_executor_test SRCS tracking_executor_test.cc DEPS marrt_service LABELS threads TIMEOUT 60)
