// Anchored track refinement (beyond the thesis; it refines FeaM, 4.3.2): KLT follows a feature
// from frame to frame with a translation-only window, and every step's small bias adds up, most
// where the patch grows or shears as the camera moves (the near floor in forward motion). Here
// each track keeps the patch it was born with (its anchor) and, after KLT, the feature is aligned
// against that patch under an affine warp (Baker-Matthews inverse compositional, on patches
// normalised to zero mean and unit variance, so exposure changes cancel). The error no longer
// accumulates over a track's life: it is that of one alignment against the birth patch. The warp
// is carried from frame to frame. When the alignment no longer holds (low correlation, a large
// jump from KLT's answer, or a warp that has grown or shrunk the patch too far), the caller
// anchors the track afresh on the frame it is in.
// Complexity: an anchor O(P²) for a P×P patch; a refinement O(I·P²) for I iterations.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"

namespace marrt {

struct AnchoredRefinerOptions {
  // Off by default: on the rendered scenes it cuts the drift and takes the camera-height bias
  // under 1 %, but the end-to-end AR demo's anchor landed 4 px from the truth with it against
  // 0.7 px without. The poses were better; the dense depth under the tap was 6 % short
  // (docs/tracking.md, "Anchored tracks").
  bool enabled = false;
  int patch_px = 11;  // odd
  int max_iterations = 6;
  // Stop when the patch's centre moves less than this in an iteration, pixels.
  double epsilon_px = 0.03;
  // The refined patch must correlate (ZNCC) with the anchor at least this much, and lie within
  // max_shift_px of KLT's answer; otherwise KLT's stands and the track is anchored afresh.
  double min_zncc = 0.8;
  double max_shift_px = 1.5;
  // A warp with a singular value outside [min_scale, max_scale] is anchored afresh: the patch has
  // grown or shrunk so far that the anchor's sampling no longer matches the image's.
  double min_scale = 0.6;
  double max_scale = 1.6;
  // The patch must pin its shape, not only its position: the smallest eigenvalue of the 6×6
  // Gauss-Newton matrix at least this fraction of the largest, or the track is not anchored (KLT
  // alone follows it for the rest of its life). At 1e-6, where only a degenerate patch is refused,
  // the affine fit on the real sets' softer textures wandered (a tenth of the tracks re-anchored
  // every frame): KITTI's ATE went from 0.05 to 0.07 % of the path, Castle's from 0.19 to 0.50 %.
  // At 0.01 they are 0.05 and 0.21 %, and the rendered scenes keep most of their gain
  // (docs/tracking.md, "Anchored tracks").
  double min_conditioning = 0.01;
  absl::Status Check() const;  // InvalidField "tracker.anchor.*"
};

// A track's birth patch: normalised values and the inverse compositional steepest-descent images.
// Each iteration then takes one pass over the warped image patch I: with its mean m and
// 1/std s, the update's right-hand side Σ sd·(s(I − m) − T) is s(Σ sd·I − m Σ sd) − Σ sd·T.
struct TrackAnchor {
  int side = 0;
  // Per pixel, row-major: ∇T · ∂W/∂p for p = (a11, a12, a21, a22, dx, dy), T itself (zero mean,
  // unit variance over the patch) and 1, so one 8-wide multiply-add per pixel sums Σ sd·I, Σ T·I
  // and Σ I.
  std::vector<float> pixels;
  Eigen::Matrix<double, 6, 1> sum_steepest;        // Σ sd
  Eigen::Matrix<double, 6, 1> sum_steepest_value;  // Σ sd·T
  Eigen::Matrix<double, 6, 6> inverse_hessian;
  static constexpr int kStride = 8;
};

// Where the anchor lies in the current frame: pixel = warp · (u) + centre for patch offsets u.
struct AnchorWarp {
  Eigen::Matrix2d linear = Eigen::Matrix2d::Identity();
};

enum class RefineOutcome {
  kRefined,     // the pixel and the warp were updated
  kUnchecked,   // the patch left the image: KLT's pixel stands, the anchor is kept
  kAnchorLost,  // the anchor no longer matches: KLT's pixel stands; anchor the track afresh
};

class AnchoredRefiner {
 public:
  explicit AnchoredRefiner(const AnchoredRefinerOptions& options) : options_(options) {}

  // The anchor of a feature at `at` in `image` (CV_8UC1); null where the patch is flat, poorly
  // conditioned for an affine warp, or not inside the image. `*outside` (when given) says which:
  // true where only the image's border stood in the way, so a later frame may anchor it.
  std::shared_ptr<const TrackAnchor> MakeAnchor(const cv::Mat& image, cv::Point2f at, bool* outside = nullptr) const;

  // Aligns `anchor` in `image`, starting from `*pixel` (KLT's) and `*warp` (the last frame's).
  RefineOutcome Refine(const cv::Mat& image, const TrackAnchor& anchor, AnchorWarp* warp, cv::Point2f* pixel) const;

  const AnchoredRefinerOptions& options() const { return options_; }

 private:
  AnchoredRefinerOptions options_;
};

}  // namespace marrt
