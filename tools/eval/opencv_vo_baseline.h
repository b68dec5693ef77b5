// The OpenCV-only baseline that marrt's tracker is timed and scored against (thesis 5.3: the
// comparison in `marrt-bench tracking` and the real-data harness): a minimal but honest
// monocular visual odometry built from stock OpenCV calls only, with the same feature budget,
// KLT window and pyramid levels as the pipeline's defaults and the same decision rules where the
// two must decide the same thing (parallax before initialising, when to add features):
//   cv::buildOpticalFlowPyramid once per frame (kept for the next one) → cv::calcOpticalFlowPyrLK
//   forward and backward (forward-backward check) → while initialising: wait until the median
//   displacement from the reference frame reaches min_init_parallax_px, then
//   cv::findEssentialMat (RANSAC) + cv::recoverPose + cv::triangulatePoints of the inliers
//   (refused below min_init_inliers points in front with reprojection <= max_reprojection_px,
//   or below min_init_median_parallax_deg median parallax: pure rotation never initialises) →
//   then cv::solvePnPRansac (EPnP hypotheses, iterative refinement) against the triangulated
//   points every frame, outliers dropped → new points by cv::triangulatePoints between a
//   track's first posed view and the current one once their rays part by
//   min_triangulation_parallax_deg → cv::goodFeaturesToTrack topping the features back up to
//   max_features (masked around existing ones) whenever fewer than redetect_fraction of
//   max_features tracks have a map point. A failed PnP is a loss: the next initialisation is
//   chained to the last pose with the scale carried over from the scene depth.
// No bucketing, no local refinement of the map, no relocalisation. World frame: the first
// reference camera, first baseline of length 1. Deterministic (OpenCV's RANSACs seed their own
// RNG; cv::theRNG is reset at creation). Complexity per frame: O(n·L·I·W²) KLT for n features,
// O(K·n) for K RANSAC iterations of PnP, O(w·h) corner detection on frames that add features.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/timing.h"

namespace marrt::eval {

struct OpenCvVoOptions {
  // cv::goodFeaturesToTrack.
  int max_features = 500;
  double quality_level = 0.005;
  double min_distance_px = 12.0;
  int block_size = 5;
  // cv::calcOpticalFlowPyrLK.
  int window_px = 21;
  int levels = 3;  // maxLevel
  int max_iterations = 30;
  double epsilon = 0.01;
  double max_forward_backward_px = 1.0;
  // Initialisation.
  double min_init_parallax_px = 12.0;  // median displacement from the reference frame
  double min_init_track_ratio = 0.5;   // below this share of the reference's features: a new reference
  int min_init_correspondences = 50;
  double essential_threshold_px = 1.0;
  double essential_confidence = 0.999;
  int min_init_inliers = 40;
  double min_init_median_parallax_deg = 1.0;
  double max_reprojection_px = 2.0;  // of a triangulated point, in both views
  // Tracking.
  int pnp_iterations = 100;
  double pnp_reprojection_px = 2.0;
  double pnp_confidence = 0.99;
  int min_pnp_inliers = 15;
  double min_triangulation_parallax_deg = 2.0;
  double redetect_fraction = 0.6;

  absl::Status Check() const;
};

// What the baseline decided for one frame. Stages timed: pyramid, klt, init, pnp, triangulate,
// detect.
struct OpenCvVoFrame {
  bool has_pose = false;
  Rigid3d world_from_cam;
  std::string state;  // INITIALIZING, TRACKING, LOST
  std::string note;
  int tracked = 0;     // features carried over from the previous frame
  int inliers = 0;     // of the pose (initialisation or PnP)
  int map_points = 0;  // tracks with a 3-D point after this frame
  StageTimings timings;
};

class OpenCvVoBaseline {
 public:
  // InvalidArgument for bad options, bad intrinsics, or a distorted camera (the baseline works on
  // undistorted pixels only).
  static absl::StatusOr<std::unique_ptr<OpenCvVoBaseline>> Create(const CameraIntrinsics& intrinsics,
                                                                  const OpenCvVoOptions& options);

  // `gray`: 8-bit, the camera's size.
  OpenCvVoFrame Process(const cv::Mat& gray);

 private:
  struct Track {
    cv::Point2f pixel;      // current frame
    cv::Point2f ref_pixel;  // initialisation reference frame
    cv::Point2f birth_pixel;
    int birth_view = -1;  // index into posed_views_ of the first posed view, -1: none yet
    int point = -1;       // index into points_, -1: none
  };

  OpenCvVoBaseline(const CameraIntrinsics& intrinsics, const OpenCvVoOptions& options);

  void TrackFeatures(const std::vector<cv::Mat>& pyramid, OpenCvVoFrame* frame);
  void StartReference(const cv::Mat& gray, OpenCvVoFrame* frame);
  void TryInitialize(const cv::Mat& gray, OpenCvVoFrame* frame);
  // E + pose + triangulation of the reference's tracks; false (with the reason in the note) when refused.
  bool Initialize(const std::vector<cv::Point2f>& ref_px, const std::vector<cv::Point2f>& cur_px, OpenCvVoFrame* frame);
  void TrackPose(const cv::Mat& gray, OpenCvVoFrame* frame);
  void TriangulateNewPoints(OpenCvVoFrame* frame);
  void Detect(const cv::Mat& gray, int birth_view, OpenCvVoFrame* frame);
  int AddPosedView(const Rigid3d& cam_from_world);
  // Triangulated points (world) of pixel pairs seen from two posed views; NaN where a point is
  // behind a camera or reprojects worse than max_reprojection_px.
  std::vector<Eigen::Vector3d> Triangulate(const Rigid3d& cam1_from_world, const Rigid3d& cam2_from_world,
                                           const std::vector<cv::Point2f>& px1,
                                           const std::vector<cv::Point2f>& px2) const;
  Eigen::Vector2d Normalized(const cv::Point2f& px) const;

  CameraIntrinsics intrinsics_;
  OpenCvVoOptions options_;
  cv::Mat k_;  // CV_64F 3x3

  std::vector<cv::Mat> prev_pyramid_;
  std::vector<Track> tracks_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<Rigid3d> posed_views_;  // cam_from_world of the views tracks were born in
  bool initialized_ = false;
  bool have_reference_ = false;
  bool after_loss_ = false;
  int reference_features_ = 0;
  Rigid3d ref_from_world_;
  Rigid3d cam_from_world_;
  double last_median_depth_ = 0.0;
};

}  // namespace marrt::eval
