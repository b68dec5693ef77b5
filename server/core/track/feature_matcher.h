// Feature Matcher (FeaM, thesis 4.3.2 / 5.3.2): pyramidal Lucas-Kanade tracking of features
// from the previous frame into the current one, with a forward-backward check that rejects
// tracks which do not come back to where they started. The pyramid of each frame is built once
// (ImagePyramid) and used for both directions and by the next frame.
// Complexity: O(n·L·I·W²) for n features, L levels, I iterations and a W×W window.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct FeatureMatcherOptions {
  int window_px = 21;
  int levels = 3;
  int max_iterations = 30;
  double epsilon = 0.01;
  // Forward-backward error beyond which a track is dropped, pixels.
  double max_forward_backward_px = 1.0;
  absl::Status Check() const;
};

// The image pyramid (with derivatives) the tracker works on.
struct ImagePyramid {
  std::vector<cv::Mat> levels;
  cv::Size size;
  bool empty() const { return levels.empty(); }
};

class FeatureMatcher {
 public:
  explicit FeatureMatcher(const FeatureMatcherOptions& options) : options_(options) {}

  ImagePyramid BuildPyramid(const cv::Mat& gray) const;

  // Tracks `prev_points` from `prev` into `cur`. `ok[i]` says whether point i survived.
  void Track(const ImagePyramid& prev, const ImagePyramid& cur, const std::vector<cv::Point2f>& prev_points,
             std::vector<cv::Point2f>* cur_points, std::vector<unsigned char>* ok) const;

  const FeatureMatcherOptions& options() const { return options_; }

 private:
  FeatureMatcherOptions options_;
};

}  // namespace marrt
