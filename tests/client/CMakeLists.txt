# The thin client's own units (client/), without a server.
marrt_add_test(client_frame_source_test
  SRCS frame_source_test.cc
  DEPS marrt_client marrt_media_testing
  LABELS unit TIMEOUT 120)

marrt_add_test(client_run_recorder_test
  SRCS run_recorder_test.cc
  DEPS marrt_client
  LABELS unit TIMEOUT 60)
