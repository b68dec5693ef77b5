#include "tools/eval/opencv_vo_baseline.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "absl/strings/str_cat.h"
#include "server/core/util/median.h"
#include "server/core/util/status_macros.h"

namespace marrt::eval {
namespace {

double RayAngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double c = std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0);
  return std::acos(c) * 180.0 / M_PI;
}

cv::Mat ProjectionMatrix(const cv::Mat& k, const Rigid3d& cam_from_world) {
  cv::Mat rt;
  cv::eigen2cv(Eigen::Matrix<double, 3, 4>(cam_from_world.Matrix3x4()), rt);
  return k * rt;
}

Rigid3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d r_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(r, r_e);
  cv::cv2eigen(tvec, t_e);
  return Rigid3d(r_e, t_e);
}

}  // namespace

absl::Status OpenCvVoOptions::Check() const {
  if (max_features < 8) return absl::InvalidArgumentError("max_features: must be at least 8");
  if (!(quality_level > 0.0 && quality_level < 1.0))
    return absl::InvalidArgumentError("quality_level: must lie in (0, 1)");
  if (!(min_distance_px >= 0.0)) return absl::InvalidArgumentError("min_distance_px: must be >= 0");
  if (block_size < 3) return absl::InvalidArgumentError("block_size: must be at least 3");
  if (window_px < 5 || window_px % 2 == 0) return absl::InvalidArgumentError("window_px: must be odd and >= 5");
  if (levels < 0 || levels > 8) return absl::InvalidArgumentError("levels: must lie in [0, 8]");
  if (max_iterations < 1 || !(epsilon > 0.0))
    return absl::InvalidArgumentError("max_iterations, epsilon: must be positive");
  if (!(max_forward_backward_px > 0.0)) return absl::InvalidArgumentError("max_forward_backward_px: must be positive");
  if (!(min_init_parallax_px >= 0.0)) return absl::InvalidArgumentError("min_init_parallax_px: must be >= 0");
  if (!(min_init_track_ratio >= 0.0 && min_init_track_ratio <= 1.0)) {
    return absl::InvalidArgumentError("min_init_track_ratio: must lie in [0, 1]");
  }
  if (min_init_correspondences < 5) return absl::InvalidArgumentError("min_init_correspondences: must be at least 5");
  if (!(essential_threshold_px > 0.0)) return absl::InvalidArgumentError("essential_threshold_px: must be positive");
  if (!(essential_confidence > 0.0 && essential_confidence < 1.0)) {
    return absl::InvalidArgumentError("essential_confidence: must lie in (0, 1)");
  }
  if (min_init_inliers < 5) return absl::InvalidArgumentError("min_init_inliers: must be at least 5");
  if (!(min_init_median_parallax_deg >= 0.0))
    return absl::InvalidArgumentError("min_init_median_parallax_deg: must be >= 0");
  if (!(max_reprojection_px > 0.0)) return absl::InvalidArgumentError("max_reprojection_px: must be positive");
  if (pnp_iterations < 1) return absl::InvalidArgumentError("pnp_iterations: must be positive");
  if (!(pnp_reprojection_px > 0.0)) return absl::InvalidArgumentError("pnp_reprojection_px: must be positive");
  if (!(pnp_confidence > 0.0 && pnp_confidence < 1.0))
    return absl::InvalidArgumentError("pnp_confidence: must lie in (0, 1)");
  if (min_pnp_inliers < 4) return absl::InvalidArgumentError("min_pnp_inliers: must be at least 4");
  if (!(min_triangulation_parallax_deg >= 0.0)) {
    return absl::InvalidArgumentError("min_triangulation_parallax_deg: must be >= 0");
  }
  if (!(redetect_fraction > 0.0 && redetect_fraction <= 1.0)) {
    return absl::InvalidArgumentError("redetect_fraction: must lie in (0, 1]");
  }
  return absl::OkStatus();
}

absl::StatusOr<std::unique_ptr<OpenCvVoBaseline>> OpenCvVoBaseline::Create(const CameraIntrinsics& intrinsics,
                                                                           const OpenCvVoOptions& options) {
  MARRT_RETURN_IF_ERROR(intrinsics.Check());
  MARRT_RETURN_IF_ERROR(options.Check());
  if (intrinsics.HasDistortion()) {
    return absl::InvalidArgumentError("camera.distortion: the OpenCV baseline works on undistorted images only");
  }
  cv::theRNG().state = 0xffffffffULL;  // OpenCV's default state: runs repeat exactly
  return std::unique_ptr<OpenCvVoBaseline>(new OpenCvVoBaseline(intrinsics, options));
}

OpenCvVoBaseline::OpenCvVoBaseline(const CameraIntrinsics& intrinsics, const OpenCvVoOptions& options)
    : intrinsics_(intrinsics), options_(options), k_(cv::Mat(intrinsics.CvK()).clone()) {}

Eigen::Vector2d OpenCvVoBaseline::Normalized(const cv::Point2f& px) const {
  return intrinsics_.PixelToNormalized(Eigen::Vector2d(px.x, px.y));
}

int OpenCvVoBaseline::AddPosedView(const Rigid3d& cam_from_world) {
  posed_views_.push_back(cam_from_world);
  return static_cast<int>(posed_views_.size()) - 1;
}

OpenCvVoFrame OpenCvVoBaseline::Process(const cv::Mat& gray) {
  OpenCvVoFrame frame;
  std::vector<cv::Mat> pyramid;
  {
    ScopedStageTimer t(&frame.timings, "pyramid");
    cv::buildOpticalFlowPyramid(gray, pyramid, cv::Size(options_.window_px, options_.window_px), options_.levels,
                                /*withDerivatives=*/true);
  }
  if (!prev_pyramid_.empty()) TrackFeatures(pyramid, &frame);
  prev_pyramid_ = std::move(pyramid);
  if (!initialized_) {
    if (!have_reference_) {
      StartReference(gray, &frame);
    } else {
      TryInitialize(gray, &frame);
    }
  } else {
    TrackPose(gray, &frame);
  }
  for (const Track& tr : tracks_) frame.map_points += tr.point >= 0;
  return frame;
}

void OpenCvVoBaseline::TrackFeatures(const std::vector<cv::Mat>& pyramid, OpenCvVoFrame* frame) {
  ScopedStageTimer t(&frame->timings, "klt");
  if (tracks_.empty()) return;
  std::vector<cv::Point2f> prev(tracks_.size()), cur, back;
  for (size_t i = 0; i < tracks_.size(); ++i) prev[i] = tracks_[i].pixel;
  std::vector<unsigned char> fwd_ok, bwd_ok;
  std::vector<float> err;
  const cv::Size win(options_.window_px, options_.window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.max_iterations,
                              options_.epsilon);
  cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid, prev, cur, fwd_ok, err, win, options_.levels, term);
  back = prev;
  cv::calcOpticalFlowPyrLK(pyramid, prev_pyramid_, cur, back, bwd_ok, err, win, options_.levels, term,
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const float w = static_cast<float>(intrinsics_.width - 1), h = static_cast<float>(intrinsics_.height - 1);
  const double max_fb2 = options_.max_forward_backward_px * options_.max_forward_backward_px;
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const cv::Point2f& p = cur[i];
    const cv::Point2f d = back[i] - prev[i];
    const bool ok =
        fwd_ok[i] && bwd_ok[i] && p.x >= 0.f && p.y >= 0.f && p.x <= w && p.y <= h && d.x * d.x + d.y * d.y <= max_fb2;
    if (!ok) continue;
    tracks_[kept] = tracks_[i];
    tracks_[kept].pixel = p;
    ++kept;
  }
  tracks_.resize(kept);
  frame->tracked = static_cast<int>(kept);
}

void OpenCvVoBaseline::Detect(const cv::Mat& gray, int birth_view, OpenCvVoFrame* frame) {
  ScopedStageTimer t(&frame->timings, "detect");
  const int wanted = options_.max_features - static_cast<int>(tracks_.size());
  if (wanted <= 0) return;
  cv::Mat mask(gray.size(), CV_8UC1, cv::Scalar(255));
  const int radius = static_cast<int>(std::ceil(options_.min_distance_px));
  for (const Track& tr : tracks_) cv::circle(mask, tr.pixel, radius, cv::Scalar(0), cv::FILLED);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, wanted, options_.quality_level, options_.min_distance_px, mask,
                          options_.block_size);
  for (const cv::Point2f& c : corners) {
    Track tr;
    tr.pixel = tr.ref_pixel = tr.birth_pixel = c;
    tr.birth_view = birth_view;
    tracks_.push_back(tr);
  }
}

void OpenCvVoBaseline::StartReference(const cv::Mat& gray, OpenCvVoFrame* frame) {
  // A new map: nothing of the old one is referred to any more.
  tracks_.clear();
  points_.clear();
  posed_views_.clear();
  Detect(gray, /*birth_view=*/-1, frame);
  reference_features_ = static_cast<int>(tracks_.size());
  have_reference_ = reference_features_ >= options_.min_init_correspondences;
  frame->state = after_loss_ ? "LOST" : "INITIALIZING";
  frame->note = have_reference_ ? "reference frame taken" : "too few features on the reference frame";
}

std::vector<Eigen::Vector3d> OpenCvVoBaseline::Triangulate(const Rigid3d& cam1_from_world,
                                                           const Rigid3d& cam2_from_world,
                                                           const std::vector<cv::Point2f>& px1,
                                                           const std::vector<cv::Point2f>& px2) const {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Eigen::Vector3d> out(px1.size(), Eigen::Vector3d::Constant(nan));
  if (px1.empty()) return out;
  cv::Mat x1(2, static_cast<int>(px1.size()), CV_64F), x2(2, static_cast<int>(px2.size()), CV_64F);
  for (size_t i = 0; i < px1.size(); ++i) {
    x1.at<double>(0, static_cast<int>(i)) = px1[i].x;
    x1.at<double>(1, static_cast<int>(i)) = px1[i].y;
    x2.at<double>(0, static_cast<int>(i)) = px2[i].x;
    x2.at<double>(1, static_cast<int>(i)) = px2[i].y;
  }
  cv::Mat x4;
  cv::triangulatePoints(ProjectionMatrix(k_, cam1_from_world), ProjectionMatrix(k_, cam2_from_world), x1, x2, x4);
  x4.convertTo(x4, CV_64F);
  const double max_err2 = options_.max_reprojection_px * options_.max_reprojection_px;
  for (size_t i = 0; i < px1.size(); ++i) {
    const int c = static_cast<int>(i);
    const double w = x4.at<double>(3, c);
    if (std::abs(w) < 1e-12) continue;
    const Eigen::Vector3d x(x4.at<double>(0, c) / w, x4.at<double>(1, c) / w, x4.at<double>(2, c) / w);
    bool good = x.allFinite();
    for (int v = 0; v < 2 && good; ++v) {
      const Eigen::Vector3d xc = (v == 0 ? cam1_from_world : cam2_from_world) * x;
      const cv::Point2f& px = v == 0 ? px1[i] : px2[i];
      if (!(xc.z() > 0.0)) {
        good = false;
        break;
      }
      const Eigen::Vector2d proj = intrinsics_.NormalizedToPixel(xc.hnormalized());
      good = (proj - Eigen::Vector2d(px.x, px.y)).squaredNorm() <= max_err2;
    }
    if (good) out[i] = x;
  }
  return out;
}

void OpenCvVoBaseline::TryInitialize(const cv::Mat& gray, OpenCvVoFrame* frame) {
  frame->state = after_loss_ ? "LOST" : "INITIALIZING";
  if (static_cast<int>(tracks_.size()) < options_.min_init_correspondences ||
      tracks_.size() < options_.min_init_track_ratio * reference_features_) {
    StartReference(gray, frame);
    frame->note = "reference frame lost its features; took a new one";
    return;
  }
  std::vector<cv::Point2f> ref_px(tracks_.size()), cur_px(tracks_.size());
  std::vector<double> displacement(tracks_.size());
  for (size_t i = 0; i < tracks_.size(); ++i) {
    ref_px[i] = tracks_[i].ref_pixel;
    cur_px[i] = tracks_[i].pixel;
    displacement[i] = cv::norm(cur_px[i] - ref_px[i]);
  }
  const double median_displacement = Median(displacement);
  if (median_displacement < options_.min_init_parallax_px) {
    frame->note = absl::StrCat("waiting for parallax: median displacement ", median_displacement, " px < ",
                               options_.min_init_parallax_px, " px");
    return;
  }
  bool initialised = false;
  {
    ScopedStageTimer t(&frame->timings, "init");
    initialised = Initialize(ref_px, cur_px, frame);
  }
  if (initialised) Detect(gray, static_cast<int>(posed_views_.size()) - 1, frame);
}

bool OpenCvVoBaseline::Initialize(const std::vector<cv::Point2f>& ref_px, const std::vector<cv::Point2f>& cur_px,
                                  OpenCvVoFrame* frame) {
  cv::Mat mask;
  const cv::Mat e = cv::findEssentialMat(ref_px, cur_px, k_, cv::RANSAC, options_.essential_confidence,
                                         options_.essential_threshold_px, mask);
  if (e.rows < 3 || e.cols != 3) {
    frame->note = "initialisation refused: no essential matrix";
    return false;
  }
  cv::Mat r, tvec;
  const int in_front = cv::recoverPose(e.rowRange(0, 3), ref_px, cur_px, k_, r, tvec, mask);
  if (in_front < options_.min_init_inliers) {
    frame->note = absl::StrCat("initialisation refused: ", in_front, " inliers in front");
    return false;
  }
  Eigen::Matrix3d r_e;
  Eigen::Vector3d t_e;
  cv::cv2eigen(r, r_e);
  cv::cv2eigen(tvec, t_e);
  const Rigid3d cur_from_ref(r_e, t_e.normalized());
  std::vector<int> index;
  std::vector<cv::Point2f> in_ref, in_cur;
  for (size_t i = 0; i < ref_px.size(); ++i) {
    if (!mask.at<unsigned char>(static_cast<int>(i))) continue;
    index.push_back(static_cast<int>(i));
    in_ref.push_back(ref_px[i]);
    in_cur.push_back(cur_px[i]);
  }
  const std::vector<Eigen::Vector3d> x_ref = Triangulate(Rigid3d(), cur_from_ref, in_ref, in_cur);
  const Eigen::Vector3d cur_centre_ref = cur_from_ref.Inverse().translation;
  std::vector<double> parallax, depths;
  for (const Eigen::Vector3d& x : x_ref) {
    if (!x.allFinite()) continue;
    parallax.push_back(RayAngleDeg(x, x - cur_centre_ref));
    depths.push_back(x.z());
  }
  const double median_parallax = Median(parallax);
  if (static_cast<int>(parallax.size()) < options_.min_init_inliers ||
      median_parallax < options_.min_init_median_parallax_deg) {
    frame->note =
        absl::StrCat("initialisation refused: ", parallax.size(), " points, median parallax ", median_parallax, " deg");
    return false;
  }
  // Scale 1 for the first map; after a loss, chained with the scale carried over from the depth.
  const double scale = after_loss_ && last_median_depth_ > 0.0 ? last_median_depth_ / Median(depths) : 1.0;
  const Rigid3d world_from_ref = ref_from_world_.Inverse();
  const int ref_view = AddPosedView(ref_from_world_);
  cam_from_world_ = Rigid3d(cur_from_ref.rotation, scale * cur_from_ref.translation) * ref_from_world_;
  AddPosedView(cam_from_world_);  // the view features detected now are born in
  for (Track& tr : tracks_) {
    tr.birth_view = ref_view;
    tr.birth_pixel = tr.ref_pixel;
    tr.point = -1;
  }
  for (size_t k = 0; k < x_ref.size(); ++k) {
    if (!x_ref[k].allFinite()) continue;
    tracks_[index[k]].point = static_cast<int>(points_.size());
    points_.push_back(world_from_ref * (scale * x_ref[k]));
  }
  initialized_ = true;
  after_loss_ = false;
  frame->state = "TRACKING";
  frame->inliers = static_cast<int>(parallax.size());
  frame->note = absl::StrCat("initialised: ", parallax.size(), " points, median parallax ", median_parallax, " deg");
  frame->has_pose = true;
  frame->world_from_cam = cam_from_world_.Inverse();
  return true;
}

void OpenCvVoBaseline::TrackPose(const cv::Mat& gray, OpenCvVoFrame* frame) {
  std::vector<size_t> with_point;
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (tracks_[i].point < 0) continue;
    const Eigen::Vector3d& x = points_[tracks_[i].point];
    with_point.push_back(i);
    object.emplace_back(x.x(), x.y(), x.z());
    image.emplace_back(tracks_[i].pixel.x, tracks_[i].pixel.y);
  }
  std::vector<int> inliers;
  bool solved = false;
  Rigid3d cam_from_world;
  {
    ScopedStageTimer t(&frame->timings, "pnp");
    if (static_cast<int>(object.size()) >= options_.min_pnp_inliers) {
      cv::Mat rvec, tvec;
      try {
        solved = cv::solvePnPRansac(object, image, k_, cv::noArray(), rvec, tvec, /*useExtrinsicGuess=*/false,
                                    options_.pnp_iterations, static_cast<float>(options_.pnp_reprojection_px),
                                    options_.pnp_confidence, inliers, cv::SOLVEPNP_ITERATIVE);
      } catch (const cv::Exception&) {
        solved = false;
      }
      if (solved) cam_from_world = FromRvecTvec(rvec, tvec);
    }
  }
  if (!solved || static_cast<int>(inliers.size()) < options_.min_pnp_inliers) {
    // Lost: remember the scene depth, re-initialise from the last pose.
    std::vector<double> depths;
    depths.reserve(object.size());
    for (const cv::Point3d& x : object) depths.push_back((cam_from_world_ * Eigen::Vector3d(x.x, x.y, x.z)).z());
    last_median_depth_ = Median(depths);
    ref_from_world_ = cam_from_world_;
    initialized_ = false;
    after_loss_ = true;
    const std::string why = absl::StrCat("tracking lost: ", inliers.size(), " PnP inliers of ", object.size());
    StartReference(gray, frame);
    frame->state = "LOST";
    frame->note = why;
    return;
  }
  cam_from_world_ = cam_from_world;
  frame->inliers = static_cast<int>(inliers.size());
  frame->state = "TRACKING";
  frame->has_pose = true;
  frame->world_from_cam = cam_from_world_.Inverse();
  // Tracks whose point disagrees with the pose are mismatches: drop them.
  std::vector<unsigned char> inlier(with_point.size(), 0), drop(tracks_.size(), 0);
  for (int k : inliers) inlier[k] = 1;
  for (size_t k = 0; k < with_point.size(); ++k) drop[with_point[k]] = !inlier[k];
  size_t kept = 0;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    if (!drop[i]) tracks_[kept++] = tracks_[i];
  }
  tracks_.resize(kept);

  TriangulateNewPoints(frame);

  int with_points = 0;
  for (const Track& tr : tracks_) with_points += tr.point >= 0;
  if (with_points < options_.redetect_fraction * options_.max_features) {
    Detect(gray, AddPosedView(cam_from_world_), frame);
  }
}

void OpenCvVoBaseline::TriangulateNewPoints(OpenCvVoFrame* frame) {
  ScopedStageTimer t(&frame->timings, "triangulate");
  // Candidates whose rays have parted enough, grouped by the view they were born in (one
  // cv::triangulatePoints call per pair of projection matrices).
  const Eigen::Quaterniond world_from_cur = cam_from_world_.rotation.conjugate();
  std::map<int, std::vector<size_t>> by_view;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const Track& tr = tracks_[i];
    if (tr.point >= 0 || tr.birth_view < 0) continue;
    const Eigen::Vector3d ray_birth =
        posed_views_[tr.birth_view].rotation.conjugate() * Normalized(tr.birth_pixel).homogeneous();
    const Eigen::Vector3d ray_cur = world_from_cur * Normalized(tr.pixel).homogeneous();
    if (RayAngleDeg(ray_birth, ray_cur) >= options_.min_triangulation_parallax_deg) by_view[tr.birth_view].push_back(i);
  }
  for (const auto& [view, members] : by_view) {
    std::vector<cv::Point2f> px1, px2;
    for (size_t i : members) {
      px1.push_back(tracks_[i].birth_pixel);
      px2.push_back(tracks_[i].pixel);
    }
    const std::vector<Eigen::Vector3d> x = Triangulate(posed_views_[view], cam_from_world_, px1, px2);
    for (size_t k = 0; k < members.size(); ++k) {
      if (!x[k].allFinite()) continue;
      tracks_[members[k]].point = static_cast<int>(points_.size());
      points_.push_back(x[k]);
    }
  }
}

}  // namespace marrt::eval
