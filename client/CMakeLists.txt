# Thin client: capture, send, show, save. Links the protos, media/ (the GStreamer sources it shares
# with the server, for `--source URI`) and the synthetic renderer (tools/synth, for
# `--source synthetic:...`), never the pipeline or anything of server/'s but the camera model.
marrt_add_library(marrt_client
  SRCS connection.cc frame_source.cc frame_encoder.cc track_client.cc calibrate_client.cc ingest_client.cc run_recorder.cc map_copy.cc
       video_writer.cc
  DEPS marrt_proto marrt_version marrt_core_camera marrt_synth marrt_media_gst opencv_imgcodecs opencv_videoio opencv_imgproc)

# marrt-load: the service benchmark (N concurrent sessions, each on its own connection); it
# scores the sessions' poses against the clip's ground truth with marrt_eval.
marrt_add_library(marrt_load
  SRCS encoded_clip.cc load_run.cc load_report.cc process_usage.cc
  DEPS marrt_client marrt_eval absl::strings absl::str_format)

marrt_add_executable(marrt-load
  SRCS load_main.cc
  DEPS marrt_load absl::flags absl::flags_parse absl::flags_usage)

marrt_add_executable(marrt-client
  SRCS main.cc
  DEPS marrt_client absl::flags absl::flags_parse absl::flags_usage absl::str_format opencv_highgui)
add_subdirectory(python)
add_subdirectory(web)
