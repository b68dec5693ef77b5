// Camera Calibrator (CaCal, thesis 4.1.2 / 5.1): intrinsics and distortion from views of a
// planar board — a chessboard (inner corners) or a ChArUco board — with OpenCV's calibration
// (Zhang's method + Levenberg–Marquardt). Each view is accepted or rejected with a reason: the
// board is not found, or the view adds no coverage (its corners lie where an accepted view's
// already are, as happens with consecutive video frames). The result is what
// camera/calibration_io.h writes: camera_matrix, distortion_coefficients, size, RMS, per-view
// errors. Complexity: detection O(w·h) per view; calibration O(I·V·C) for I iterations, V views
// and C corners — done once, off the real-time path.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/board_detector.h"
#include "server/core/camera/camera_intrinsics.h"

namespace marrt {

struct BoardCalibratorOptions {
  BoardSpec board;  // 9x6 inner corners of 25 mm by default
  // A view none of whose corners moves more than this (pixels) from an accepted view's adds no coverage.
  double min_view_change_px = 10.0;
  // Views needed before calibrating.
  int min_views = 4;
  // fx = fy (OpenCV's CALIB_FIX_ASPECT_RATIO with ratio 1).
  bool fix_aspect_ratio = false;
  absl::Status Check() const;
};

// What happened to one view.
struct ViewResult {
  int index = 0;
  bool accepted = false;
  std::string reason;  // why it was rejected
  int corners = 0;
};

struct CalibrationReport {
  CameraIntrinsics intrinsics;
  double rms_px = 0.0;
  std::vector<int> used_views;            // indices of the accepted views
  std::vector<double> per_view_error_px;  // RMS reprojection error of each used view
  std::vector<ViewResult> rejected;       // every rejected view, with its reason
};

class BoardCalibrator {
 public:
  static absl::StatusOr<BoardCalibrator> Create(const BoardCalibratorOptions& options);

  // Detects the board in an 8-bit grey (or BGR) view and keeps it if it adds coverage. Views
  // must all have the same size; a view of another size is rejected.
  ViewResult AddView(const cv::Mat& image);

  // Calibrates from the accepted views. FAILED_PRECONDITION with the counts when too few.
  absl::StatusOr<CalibrationReport> Calibrate() const;

  int accepted_views() const { return static_cast<int>(corners_.size()); }
  const BoardCalibratorOptions& options() const { return options_; }

 private:
  explicit BoardCalibrator(const BoardCalibratorOptions& options) : options_(options) {}

  // Corners found in the view and their board coordinates; false with a reason if none.

  BoardCalibratorOptions options_;
  cv::Size image_size_;
  int next_index_ = 0;
  std::vector<int> view_indices_;
  std::vector<std::vector<cv::Point2f>> corners_;
  std::vector<std::vector<cv::Point3f>> board_points_;
  std::vector<std::vector<int>> corner_ids_;
  std::vector<ViewResult> rejected_;
};

}  // namespace marrt
