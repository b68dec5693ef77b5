#include "server/core/camera/board_calibrator.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/core/util/field_error.h"

namespace marrt {
namespace {

// Largest distance between the corners two views share (by id), or infinity if they share none.
// The largest, not the mean: tilting the board about its centre moves its edges and barely its
// middle, and such views are what pins the focal length.
double MaxCornerChange(const std::vector<cv::Point2f>& a, const std::vector<int>& a_ids,
                       const std::vector<cv::Point2f>& b, const std::vector<int>& b_ids) {
  std::map<int, cv::Point2f> by_id;
  for (size_t i = 0; i < b.size(); ++i) by_id[b_ids[i]] = b[i];
  double largest = -1.0;
  for (size_t i = 0; i < a.size(); ++i) {
    auto it = by_id.find(a_ids[i]);
    if (it != by_id.end()) largest = std::max(largest, cv::norm(a[i] - it->second));
  }
  return largest < 0.0 ? INFINITY : largest;
}

}  // namespace

absl::Status BoardCalibratorOptions::Check() const {
  if (absl::Status s = board.Check(); !s.ok()) return s;
  if (!(min_view_change_px >= 0.0)) return InvalidField("min_view_change_px", "must not be negative");
  if (min_views < 3) return InvalidField("min_views", "must be at least 3");
  return absl::OkStatus();
}

absl::StatusOr<BoardCalibrator> BoardCalibrator::Create(const BoardCalibratorOptions& options) {
  if (absl::Status st = options.Check(); !st.ok()) return st;
  return BoardCalibrator(options);
}

ViewResult BoardCalibrator::AddView(const cv::Mat& image) {
  ViewResult result;
  result.index = next_index_++;
  cv::Mat gray = image;
  if (image.channels() == 3) cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  if (gray.empty() || gray.type() != CV_8UC1) {
    result.reason = "not an 8-bit grey or BGR image";
  } else if (!image_size_.empty() && gray.size() != image_size_) {
    result.reason = absl::StrCat("size ", gray.cols, "x", gray.rows, " differs from the first view's ",
                                 image_size_.width, "x", image_size_.height);
  } else {
    BoardDetection detection;
    std::string reason;
    try {
      if (!DetectBoard(gray, options_.board, &detection, &reason)) result.reason = reason;
    } catch (const cv::Exception& e) {
      result.reason = absl::StrCat("board detection failed: ", e.what());
    }
    std::vector<cv::Point2f>& corners = detection.corners;
    std::vector<int>& ids = detection.ids;
    result.corners = static_cast<int>(corners.size());
    if (result.reason.empty()) {
      for (size_t v = 0; v < corners_.size(); ++v) {
        const double change = MaxCornerChange(corners, ids, corners_[v], corner_ids_[v]);
        if (change < options_.min_view_change_px) {
          result.reason =
              absl::StrFormat("adds no coverage: corners within %.1f px of view %d", change, view_indices_[v]);
          break;
        }
      }
    }
    if (result.reason.empty()) {
      if (image_size_.empty()) image_size_ = gray.size();
      result.accepted = true;
      view_indices_.push_back(result.index);
      corners_.push_back(std::move(corners));
      board_points_.push_back(std::move(detection.board_points));
      corner_ids_.push_back(std::move(ids));
    }
  }
  if (!result.accepted) rejected_.push_back(result);
  return result;
}

absl::StatusOr<CalibrationReport> BoardCalibrator::Calibrate() const {
  if (accepted_views() < options_.min_views) {
    std::string message = absl::StrCat("calibration needs ", options_.min_views, " views with the board; ",
                                       accepted_views(), " accepted, ", rejected_.size(), " rejected");
    for (size_t i = 0; i < rejected_.size() && i < 5; ++i) {
      absl::StrAppend(&message, i == 0 ? " (" : "; ", "view ", rejected_[i].index, ": ", rejected_[i].reason);
    }
    if (!rejected_.empty()) absl::StrAppend(&message, rejected_.size() > 5 ? "; ...)" : ")");
    return absl::FailedPreconditionError(message);
  }
  cv::Mat k = cv::Mat::eye(3, 3, CV_64F), d;
  std::vector<cv::Mat> rvecs, tvecs;
  int flags = 0;
  if (options_.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  CalibrationReport report;
  try {
    report.rms_px = cv::calibrateCamera(board_points_, corners_, image_size_, k, d, rvecs, tvecs, flags);
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("calibration failed: ", e.what()));
  }
  report.intrinsics.width = image_size_.width;
  report.intrinsics.height = image_size_.height;
  report.intrinsics.fx = k.at<double>(0, 0);
  report.intrinsics.fy = k.at<double>(1, 1);
  report.intrinsics.cx = k.at<double>(0, 2);
  report.intrinsics.cy = k.at<double>(1, 2);
  report.intrinsics.distortion.assign(d.begin<double>(), d.end<double>());
  if (absl::Status st = report.intrinsics.Check(); !st.ok()) {
    return absl::InternalError(absl::StrCat("calibration diverged: ", st.message()));
  }
  report.used_views = view_indices_;
  for (size_t v = 0; v < corners_.size(); ++v) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(board_points_[v], rvecs[v], tvecs[v], k, d, projected);
    double sum = 0.0;
    for (size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2f e = projected[i] - corners_[v][i];
      sum += e.dot(e);
    }
    report.per_view_error_px.push_back(std::sqrt(sum / projected.size()));
  }
  report.rejected = rejected_;
  return report;
}

}  // namespace marrt
