marrt_add_test(image_decoder_test
  SRCS image_decoder_test.cc
  DEPS marrt_ingest
  LABELS unit TIMEOUT 30)
