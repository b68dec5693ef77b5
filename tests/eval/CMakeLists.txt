# Tests of the evaluator, the data-set loaders and the tracker runs (tools/eval), and the tracker on
# the real sets.

marrt_add_test(eval_test
  SRCS eval_test.cc
  DEPS marrt_eval
  LABELS unit TIMEOUT 60)

# The loaders' conversions: parsing on small files written by the test, and on the real sets
# (skipped when ../shared/data is absent) that matched features lie on the epipolar lines the
# converted ground truth implies.
marrt_add_test(dataset_loaders_test
  SRCS dataset_loaders_test.cc
  DEPS marrt_eval_data opencv_video opencv_calib3d
  LABELS unit TIMEOUT 60)

marrt_add_test(tracker_run_test
  SRCS tracker_run_test.cc
  DEPS marrt_eval_tracking
  LABELS unit TIMEOUT 30)

# The baseline is an honest tracker: it tracks a rendered orbit accurately and refuses to
# initialise from pure rotation (renders with EGL; a few seconds).
marrt_add_test(opencv_vo_baseline_test
  SRCS opencv_vo_baseline_test.cc
  DEPS marrt_eval_tracking marrt_eval marrt_synth
  LABELS unit TIMEOUT 120)

# TrackingPipeline on real footage with checked ground truth (KITTI, ViSP Castle-simu) and on
# a static camera with moving people (vtest.avi), against the OpenCV baseline on the same
# frames; skipped when ../shared/data is absent. Each data set well under a minute.
marrt_add_test(real_data_test
  SRCS real_data_test.cc
  DEPS marrt_eval_data marrt_eval_tracking marrt_eval
  LABELS realdata TIMEOUT 180)
