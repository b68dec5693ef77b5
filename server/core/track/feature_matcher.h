// Feature Matcher (FeaM, thesis 4.3.2 / 5.3.2): pyramidal Lucas-Kanade tracking of features
// from the previous frame into the current one, with two checks: forward-backward (the track
// must come back to where it started) and the zero-mean normalised cross-correlation of the
// patches around both ends (the thesis' ZMCC; KLT minimises a squared difference and can settle
// on a patch that only resembles the original after a brightness change or an occlusion). The
// pyramid of each frame is built once (ImagePyramid) and used for both directions and by the
// next frame. Its level 0 derivative image is the frame's shared FrameDerivatives (IGraC, the
// Pre-processor's stage `igrac`), not a gradient pass of its own: BuildPyramid(frame) only pads
// the level-0 image and builds the coarser levels, and the result is bit-identical to
// cv::buildOpticalFlowPyramid(withDerivatives = true) of the same image.
// Complexity: building O(P) (level 0: a padded copy; levels 1..L: O(P/3) together); tracking
// O(n·L·I·W²) for n features, L levels, I iterations and a W×W window, plus O(n·P²) for the P×P
// correlation patches.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "server/core/preprocess/gradient_calculator.h"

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

// The image pyramid (with derivatives) the tracker works on, in cv::buildOpticalFlowPyramid's
// layout: levels[2k] the image of level k, levels[2k + 1] its CV_16SC2 Scharr derivatives, each a
// view with window_px pixels of border (reflected image, zero derivatives) around it.
struct ImagePyramid {
  std::vector<cv::Mat> levels;
  cv::Size size;
  bool empty() const { return levels.empty(); }
};

class FeatureMatcher {
 public:
  explicit FeatureMatcher(const FeatureMatcherOptions& options) : options_(options) {}

  // From the frame's shared derivatives: level 0 is frame.smoothed with frame.dxdy (which must be
  // Scharr's: the LK step assumes its scale; CHECKed). The derivatives are used in place when
  // their zero margin covers the window (margin_px >= window_px), else copied into one that does.
  ImagePyramid BuildPyramid(const FrameDerivatives& frame) const;

  // Stand-alone: takes the derivatives of `gray` (CV_8UC1) first, with the window as margin.
  ImagePyramid BuildPyramid(const cv::Mat& gray) const;

  // Tracks `prev_points` from `prev` into `cur`. `ok[i]` says whether point i survived both checks.
  void Track(const ImagePyramid& prev, const ImagePyramid& cur, const std::vector<cv::Point2f>& prev_points,
             std::vector<cv::Point2f>* cur_points, std::vector<unsigned char>* ok) const;

  const FeatureMatcherOptions& options() const { return options_; }

 private:
  FeatureMatcherOptions options_;
};

}  // namespace marrt
