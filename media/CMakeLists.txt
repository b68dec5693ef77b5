# Media: what the server and marrt-client both need to read cameras and images, outside server/
# (the client links this, never the pipeline). Depends only on marrt_core_util's status helpers.

# IFoCo (thesis 4.2.3): JPEG/PNG decoding with limits checked before allocation, and the raw pixel
# formats clients push (grey, RGB/BGR, NV12, YUYV, Bayer) to grey and colour.
marrt_add_library(marrt_media
  SRCS image_decoder.cc pixel_format.cc
  DEPS marrt_core_util PkgConfig::TURBOJPEG opencv_core opencv_imgproc opencv_imgcodecs)

# FraGra (thesis 4.2.1): GStreamer sources (v4l2src, rtspsrc, uridecodebin, videotestsrc, a raw
# pipeline) with live-source settings and reconnects, the URI forms and the policy for which a
# remote caller may open. gio-2.0: only to name the cause of an http(s) source's failed connection.
pkg_check_modules(GST REQUIRED IMPORTED_TARGET gstreamer-1.0 gstreamer-app-1.0 gstreamer-video-1.0 gio-2.0)
marrt_add_library(marrt_media_gst
  SRCS source_uri.cc source_policy.cc gst_runtime.cc gst_source.cc
  DEPS marrt_media PkgConfig::GST opencv_core opencv_imgproc absl::strings absl::synchronization glog::glog)
