# Thin client: capture, send, show, save. Links the protos, media/ (the GStreamer sources it shares
# with the server, for `--source URI`) and the synthetic renderer (tools/synth, for
# `--source synthetic:...`), never the pipeline or anything of server/'s but the camera model.
marrt_add_library(marrt_client
  SRCS connection.cc frame_source.cc frame_encoder.cc track_client.cc calibrate_client.cc ingest_client.cc run_recorder.cc map_copy.cc
       video_writer.cc
  DEPS marrt_proto marrt_version marrt_core_camera marrt_synth marrt_media_gst opencv_imgcodecs opencv_videoio opencv_imgproc)

marrt_add_executable(marrt-client
  SRCS main.cc
  DEPS marrt_client absl::flags absl::flags_parse absl::flags_usage absl::str_format opencv_highgui)
add_subdirectory(python)
add_subdirectory(web)
