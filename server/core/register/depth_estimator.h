// Register, DeEst (thesis 4.5.1): dense depth for a keyframe from a second view of the scene
// with a known relative pose (both poses from the tracker), so that virtual content can be hidden
// behind real surfaces and clients get a depth map.
//
// Method: both grey images are resized to `working_width`, rectified with cv::stereoRectify for
// the pair's relative pose (lens distortion included), matched with StereoSGBM (or StereoBM),
// and each disparity d becomes depth Z = f·B/d in the rectified key camera; every pixel of the
// key view then takes the depth of the rectified pixel it maps to (nearest, rotated back into
// the key camera). Pairs whose baseline runs vertically in the image are transposed, and pairs
// whose second view lies to the left flipped, so the matcher always sees a left-right pair with
// the key view on the left. A baseline along the optical axis cannot be rectified usefully
// (the epipole lies inside the image): such pairs are refused (`min_lateral_fraction`).
// Depth is in the poses' units: metres when the map is metric, map units otherwise.
//
// Complexity: O(W·H·D) for the matcher at W x H working pixels and D disparities, plus O(W·H)
// for resizing, rectification and the map back into the key view. At 320x240, D = 64: see
// `marrt-bench register`.
// Thread-compatible: one estimator per thread (it keeps the working pixels' rays of the last
// camera).
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/timing.h"

namespace marrt {

struct DepthEstimatorOptions {
  // Images are resized to this width (height in proportion) before matching; 0: full size.
  int working_width = 320;
  // sgbm_3way: StereoSGBM over 3 directions (OpenCV's MODE_SGBM_3WAY, parallel); sgbm: over 5
  // directions (MODE_SGBM, one thread); bm: StereoBM. On the rendered orbit 3-way matches 5-way's
  // accuracy (2.1 % median error) in ~3/4 of its time (marrt-bench register --sections depth).
  std::string matcher = "sgbm_3way";
  int num_disparities = 64;   // search range in working pixels; a multiple of 16
  int block_size = 5;         // odd; SGBM's block, BM's window (BM needs >= 5)
  int uniqueness_ratio = 10;  // percent margin of the best cost over the second best
  int speckle_window = 100;   // speckle filter: region size (0: off) and disparity range
  int speckle_range = 2;
  int max_left_right_diff = 1;  // left-right consistency in pixels (-1: no check)
  // Disparities below this many working pixels are refused: too far for their depth to hold.
  double min_disparity_px = 1.0;
  // The baseline's component across the key view's optical axis, as a fraction of its length,
  // must be at least this (1: purely sideways).
  double min_lateral_fraction = 0.5;

  absl::Status Check() const;
};

// Depth in the key view at working size.
struct KeyframeDepth {
  cv::Mat depth;                // CV_32F, z in the key camera (pose units), 0 where unknown
  cv::Mat points;               // CV_32FC3, the 3-D point in the key camera behind each depth
  CameraIntrinsics intrinsics;  // of `depth` (the key camera scaled to the working size)
  double valid_fraction = 0.0;  // of the pixels with a depth
  double median_disparity_px = 0.0;
  double baseline = 0.0;  // in pose units
  StageTimings timings;   // resize, rectify (maps + remap), match, backmap
};

class DepthEstimator {
 public:
  explicit DepthEstimator(const DepthEstimatorOptions& options = {});

  // `key_gray` and `other_gray`: CV_8UC1 of the camera's size. `other_from_key`: the second
  // view's camera from the key view's camera. InvalidArgument names the bad argument; a pair
  // that cannot be rectified usefully (no baseline, baseline along the optical axis) gives
  // FailedPrecondition with the reason.
  absl::StatusOr<KeyframeDepth> Estimate(const cv::Mat& key_gray, const cv::Mat& other_gray,
                                         const Rigid3d& other_from_key, const CameraIntrinsics& camera) const;

  // The matcher alone on a rectified pair (CV_8UC1, same size, the left view's disparities,
  // x_right = x_left - d): CV_16S, 16 x disparity in pixels, <= 0 where unknown.
  cv::Mat MatchRectified(const cv::Mat& left_gray, const cv::Mat& right_gray) const;

  const DepthEstimatorOptions& options() const { return options_; }

 private:
  // The normalised undistorted rays of `work`'s pixels, row by row; recomputed only when the
  // camera changes.
  const std::vector<cv::Point2f>& WorkingRays(const CameraIntrinsics& work) const;

  DepthEstimatorOptions options_;
  // Normalised undistorted rays of the working pixels, for the camera they were computed for.
  mutable CameraIntrinsics rays_camera_;
  mutable std::vector<cv::Point2f> rays_;
};

}  // namespace marrt
