# The trajectory evaluator: Umeyama alignment, timestamp association, ATE/RPE metrics
# (marrt_eval) and the marrt-eval tool that prints them as JSON (tests: tests/eval).

marrt_add_library(marrt_eval
  SRCS alignment.cc association.cc trajectory_metrics.cc
  DEPS marrt_core_util Eigen3::Eigen absl::status absl::statusor absl::strings)

marrt_add_executable(marrt-eval
  SRCS eval_main.cc
  DEPS marrt_eval marrt_version)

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
