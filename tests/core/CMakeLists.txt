# Unit tests of server/core, one test per core unit, mirroring the source tree.

marrt_add_test(trajectory_io_test
  SRCS util/trajectory_io_test.cc
  DEPS marrt_core_util
  LABELS unit TIMEOUT 30)

marrt_add_test(calibration_io_test
  SRCS camera/calibration_io_test.cc
  DEPS marrt_core_camera
  LABELS unit TIMEOUT 30)

marrt_add_test(pixel_format_test
  SRCS preprocess/pixel_format_test.cc
  DEPS marrt_core_preprocess
  LABELS unit TIMEOUT 30)

marrt_add_test(understand_test
  SRCS understand/understand_test.cc
  DEPS marrt_core_understand
  LABELS unit TIMEOUT 60)

marrt_add_test(latest_mailbox_test
  SRCS util/latest_mailbox_test.cc
  DEPS marrt_core_util
  LABELS unit TIMEOUT 30)

# The core on rendered sequences (renders with EGL; a few seconds).
marrt_add_test(tracking_pipeline_test
  SRCS pipeline/tracking_pipeline_test.cc
  DEPS marrt_core_pipeline marrt_synth marrt_eval
  LABELS unit TIMEOUT 300)
