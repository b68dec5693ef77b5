// Feature Matcher (FeaM, thesis 4.3.2 / 5.3.2): pyramidal Lucas-Kanade tracking of features
// from the previous frame into the current one, with two checks: forward-backward (the track
// must come back to where it started) and the zero-mean normalised cross-correlation of the
// patches around both ends (the thesis' ZMCC; KLT minimises a squared difference and can settle
// on a patch that only resembles the original after a brightness change or an occlusion). The
// pyramid of each frame is built once (ImagePyramid) and used for both directions and by the
// next frame.
// Complexity: O(n·L·I·W²) for n features, L levels, I iterations and a W×W window, plus O(n·P²)
// for the P×P correlation patches.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct FeatureMatcherOptions {
  // 15×15 windows and 20 iterations: about half the time of OpenCV's 21×21 and 30 at the same
  // tracking accuracy on the rendered sequences (marrt-bench tracking).
  int window_px = 15;
  int levels = 3;
  int max_iterations = 20;
  double epsilon = 0.02;
  // Forward-backward error beyond which a track is dropped, pixels.
  double max_forward_backward_px = 1.0;
  // ZMCC check: the patches (zncc_patch_px square, odd) around both ends of a track must
  // correlate at least this much (in [-1, 1]; -1 turns the check off).
  double min_zncc = 0.8;
  int zncc_patch_px = 9;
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

  // Tracks `prev_points` from `prev` into `cur`. `ok[i]` says whether point i survived both checks.
  void Track(const ImagePyramid& prev, const ImagePyramid& cur, const std::vector<cv::Point2f>& prev_points,
             std::vector<cv::Point2f>* cur_points, std::vector<unsigned char>* ok) const;

  const FeatureMatcherOptions& options() const { return options_; }

 private:
  FeatureMatcherOptions options_;
};

}  // namespace marrt
