# The trajectory evaluator: Umeyama alignment, timestamp association, ATE/RPE metrics
# (marrt_eval), the marrt-eval tool that prints them as JSON, and their tests.

marrt_add_library(marrt_eval
  SRCS alignment.cc association.cc trajectory_metrics.cc
  DEPS marrt_core_util Eigen3::Eigen absl::status absl::statusor absl::strings)

marrt_add_executable(marrt-eval
  SRCS eval_main.cc
  DEPS marrt_eval marrt_version)

marrt_add_test(eval_test
  SRCS eval_test.cc
  DEPS marrt_eval
  LABELS unit TIMEOUT 60)

# Real data sets, one loader per ground-truth convention, each converting to world_from_cam at
# the edge: KITTI odometry (T_world_from_cam + P0), ViSP simulated sequences (cMo + XML camera),
# videos without ground truth.
marrt_add_library(marrt_eval_data
  SRCS image_sequence.cc kitti_sequence.cc visp_sequence.cc video_sequence.cc
  DEPS marrt_core_camera marrt_core_util opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio
       absl::status absl::statusor absl::strings)

# Tracker runs for thesis 5.3: the OpenCV-only baseline VO, the timed run of any tracker over a
# sequence, and the adapters of both trackers (used by marrt-bench tracking and real_data_test).
marrt_add_library(marrt_eval_tracking
  SRCS opencv_vo_baseline.cc tracker_run.cc tracker_adapters.cc
  DEPS marrt_core_pipeline marrt_core_camera marrt_core_util opencv_core opencv_imgproc opencv_video opencv_calib3d
       absl::status absl::statusor absl::strings)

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
