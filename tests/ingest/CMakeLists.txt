marrt_add_test(image_decoder_test
  SRCS image_decoder_test.cc
  DEPS marrt_ingest
  LABELS unit TIMEOUT 30)

pkg_check_modules(GST_RTSP_SERVER REQUIRED IMPORTED_TARGET gstreamer-rtsp-server-1.0)
marrt_add_test(gst_source_test
  SRCS gst_source_test.cc source_uri_test.cc
  DEPS marrt_ingest_gst PkgConfig::GST_RTSP_SERVER
  LABELS unit TIMEOUT 120)
