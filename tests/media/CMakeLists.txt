# Test support for the GStreamer source tests: the test clip and a bounded HTTP/1.1 server.
marrt_add_library(marrt_media_testing
  SRCS gst_test_media.cc loopback_http_server.cc
  DEPS marrt_media_gst absl::strings absl::status absl::statusor absl::synchronization Threads::Threads)

marrt_add_test(image_decoder_test
  SRCS image_decoder_test.cc
  DEPS marrt_media
  LABELS unit TIMEOUT 30)

pkg_check_modules(GST_RTSP_SERVER REQUIRED IMPORTED_TARGET gstreamer-rtsp-server-1.0)
marrt_add_test(gst_source_test
  SRCS gst_source_test.cc source_uri_test.cc
  DEPS marrt_media_gst marrt_media_testing PkgConfig::GST_RTSP_SERVER
  LABELS threads TIMEOUT 120)

# http:// sources (souphttpsrc, gstreamer1.0-plugins-good) against the loopback HTTP server.
marrt_add_test(http_source_test
  SRCS http_source_test.cc
  DEPS marrt_media_gst marrt_media_testing
  LABELS threads TIMEOUT 120)

marrt_add_test(source_policy_test
  SRCS source_policy_test.cc
  DEPS marrt_media_gst
  LABELS unit TIMEOUT 30)

# IFoCo's raw pixel formats: every format to grey and colour, strides, and the size checks.
marrt_add_test(pixel_format_test
  SRCS pixel_format_test.cc
  DEPS marrt_media
  LABELS unit TIMEOUT 30)
