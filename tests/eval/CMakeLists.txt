# The trajectory evaluator: Umeyama alignment, timestamp association, ATE/RPE metrics
# (marrt_eval), the marrt-eval tool that prints them as JSON, and their tests.

marrt_add_library(marrt_eval
  SRCS alignment.cc association.cc trajectory_metrics.cc
  DEPS marrt_core_util Eigen3::Eigen absl::status absl::statusor absl::strings)

marrt_add_executable(marrt-eval
  SRCS eval_main.cc
  DEPS marrt_eval)

marrt_add_test(eval_test
  SRCS eval_test.cc
  DEPS marrt_eval
  LABELS unit TIMEOUT 60)
