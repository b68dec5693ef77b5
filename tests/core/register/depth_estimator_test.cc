// DeEst against the rendered scene's exact depth: pairs in every direction across the image
// (so transposition and flipping are exercised), a pair taken from a camera path with rotation,
// the refusal of a baseline along the optical axis, and bad input.
#include "server/core/register/depth_estimator.h"
#include "server/core/register/depth_reprojector.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "server/core/util/field_error.h"
#include "server/core/util/timing.h"
#include "tools/synth/gl_scene_renderer.h"
#include "tools/synth/scenario.h"
#include "tools/synth/scene.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

struct DepthError {
  double valid_fraction = 0.0;
  double median_relative_error = 1.0;
};

// Median |z - z_true| / z_true over the pixels with a depth; ground truth sampled at the
// working pixel centres (nearest full-resolution pixel).
DepthError Compare(const KeyframeDepth& estimate, const cv::Mat& true_depth_full) {
  cv::Mat true_depth;
  cv::resize(true_depth_full, true_depth, estimate.depth.size(), 0, 0, cv::INTER_NEAREST);
  std::vector<double> errors;
  for (int y = 0; y < estimate.depth.rows; ++y) {
    for (int x = 0; x < estimate.depth.cols; ++x) {
      const float z = estimate.depth.at<float>(y, x), z_true = true_depth.at<float>(y, x);
      if (z > 0.0f && z_true > 0.0f) errors.push_back(std::abs(z - z_true) / z_true);
    }
  }
  DepthError out;
  out.valid_fraction = estimate.valid_fraction;
  if (!errors.empty()) {
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    out.median_relative_error = errors[errors.size() / 2];
  }
  return out;
}

class DepthEstimatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scene_ = new synth::Scene(synth::BuildScene(3));
    camera_ = new CameraIntrinsics(synth::SynthIntrinsics(640, 480));
    auto renderer = synth::GlSceneRenderer::Create(*scene_, *camera_);
    ASSERT_TRUE(renderer.ok()) << renderer.status();
    renderer_ = renderer->release();
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete camera_;
    delete scene_;
  }

  static synth::RenderedView Render(const Rigid3d& world_from_cam) {
    auto view = renderer_->Render(world_from_cam);
    EXPECT_TRUE(view.ok()) << view.status();
    return *view;
  }
  static cv::Mat Gray(const synth::RenderedView& view) {
    cv::Mat gray;
    cv::cvtColor(view.bgr, gray, cv::COLOR_BGR2GRAY);
    return gray;
  }
  static Rigid3d KeyPose() { return synth::ScenarioWorldFromCam(synth::Scenario::kOrbit, *scene_, 1, 30, 120); }

  static synth::Scene* scene_;
  static CameraIntrinsics* camera_;
  static synth::GlSceneRenderer* renderer_;
};

synth::Scene* DepthEstimatorTest::scene_ = nullptr;
CameraIntrinsics* DepthEstimatorTest::camera_ = nullptr;
synth::GlSceneRenderer* DepthEstimatorTest::renderer_ = nullptr;

TEST_F(DepthEstimatorTest, MatchesRenderedDepthForBaselinesInEveryImageDirection) {
  const Rigid3d world_from_key = KeyPose();
  const synth::RenderedView key = Render(world_from_key);
  const cv::Mat key_gray = Gray(key);
  const DepthEstimator estimator;
  // The second camera 25 cm to the right, left, below and above the key camera (its own axes).
  const Eigen::Vector3d offsets[] = {{0.25, 0, 0}, {-0.25, 0, 0}, {0, 0.25, 0}, {0, -0.25, 0}};
  for (const Eigen::Vector3d& offset : offsets) {
    const Rigid3d world_from_other(world_from_key.rotation, world_from_key * offset);
    const synth::RenderedView other = Render(world_from_other);
    const Rigid3d other_from_key = world_from_other.Inverse() * world_from_key;
    auto depth = estimator.Estimate(key_gray, Gray(other), other_from_key, *camera_);
    ASSERT_TRUE(depth.ok()) << depth.status();
    EXPECT_EQ(depth->depth.cols, 320);
    EXPECT_EQ(depth->depth.rows, 240);
    const DepthError error = Compare(*depth, key.depth_m);
    std::printf("offset (%+.2f, %+.2f) m: valid %.1f %%, median relative error %.2f %%, median disparity %.1f px\n",
                offset.x(), offset.y(), 100.0 * error.valid_fraction, 100.0 * error.median_relative_error,
                depth->median_disparity_px);
    EXPECT_GE(error.valid_fraction, 0.60) << offset.transpose();
    EXPECT_LE(error.median_relative_error, 0.05) << offset.transpose();
  }
}

TEST_F(DepthEstimatorTest, MatchesRenderedDepthForAPairFromACameraPath) {
  // Frames 30 and 36 of the orbit: 0.26 m apart, the view turned by ~4 degrees.
  const Rigid3d world_from_key = KeyPose();
  const Rigid3d world_from_other = synth::ScenarioWorldFromCam(synth::Scenario::kOrbit, *scene_, 1, 36, 120);
  const synth::RenderedView key = Render(world_from_key);
  const synth::RenderedView other = Render(world_from_other);
  for (const char* matcher : {"sgbm_3way", "sgbm", "bm"}) {
    DepthEstimatorOptions options;
    options.matcher = matcher;
    ASSERT_TRUE(options.Check().ok());
    auto depth =
        DepthEstimator(options).Estimate(Gray(key), Gray(other), world_from_other.Inverse() * world_from_key, *camera_);
    ASSERT_TRUE(depth.ok()) << depth.status();
    const DepthError error = Compare(*depth, key.depth_m);
    std::printf("%s: valid %.1f %%, median relative error %.2f %%\n", matcher, 100.0 * error.valid_fraction,
                100.0 * error.median_relative_error);
    EXPECT_LE(error.median_relative_error, 0.05) << matcher;
    // Block matching leaves the weakly textured pixels empty; SGBM fills them.
    EXPECT_GE(error.valid_fraction, std::string(matcher) == "bm" ? 0.30 : 0.60) << matcher;
  }
}

TEST_F(DepthEstimatorTest, ReprojectedDepthMatchesALaterViewsRenderedDepth) {
  // The keyframe depth of frames 30/36 carried into frame 40's view (0.44 m on).
  const Rigid3d world_from_key = KeyPose();
  const Rigid3d world_from_other = synth::ScenarioWorldFromCam(synth::Scenario::kOrbit, *scene_, 1, 36, 120);
  const Rigid3d world_from_later = synth::ScenarioWorldFromCam(synth::Scenario::kOrbit, *scene_, 1, 40, 120);
  auto depth = DepthEstimator().Estimate(Gray(Render(world_from_key)), Gray(Render(world_from_other)),
                                         world_from_other.Inverse() * world_from_key, *camera_);
  ASSERT_TRUE(depth.ok()) << depth.status();
  const synth::RenderedView later = Render(world_from_later);
  KeyframeDepth carried;
  const Stopwatch watch;
  carried.depth = ReprojectDepth(*depth, world_from_later.Inverse() * world_from_key, camera_->Resized(320, 240));
  std::printf("reprojection took %.2f ms\n", watch.ElapsedSeconds() * 1e3);
  carried.valid_fraction = ValidDepthFraction(carried.depth);
  const DepthError error = Compare(carried, later.depth_m);
  std::printf("carried 0.44 m on: valid %.1f %%, median relative error %.2f %%\n", 100.0 * error.valid_fraction,
              100.0 * error.median_relative_error);
  EXPECT_GE(error.valid_fraction, 0.45);  // measured 51.8 %: the keyframe saw 63.5 %, frame 40 sees new parts
  EXPECT_LE(error.median_relative_error, 0.05);
  // Into its own view it is the keyframe's depth again, its small holes filled.
  const cv::Mat same = ReprojectDepth(*depth, Rigid3d(), depth->intrinsics);
  EXPECT_GE(ValidDepthFraction(same), depth->valid_fraction);
  const cv::Mat known = depth->depth > 0.0f;
  EXPECT_LE(cv::norm(same, depth->depth, cv::NORM_INF, known), 1e-4);
}

TEST_F(DepthEstimatorTest, DepthScalesWithThePoses) {
  // Poses in map units (here half a metre per unit) give depth in map units.
  const Rigid3d world_from_key = KeyPose();
  const Rigid3d world_from_other(world_from_key.rotation, world_from_key * Eigen::Vector3d(0.25, 0, 0));
  const synth::RenderedView key = Render(world_from_key), other = Render(world_from_other);
  Rigid3d other_from_key = world_from_other.Inverse() * world_from_key;
  other_from_key.translation *= 2.0;
  auto depth = DepthEstimator().Estimate(Gray(key), Gray(other), other_from_key, *camera_);
  ASSERT_TRUE(depth.ok()) << depth.status();
  EXPECT_LE(Compare(*depth, 2.0 * key.depth_m).median_relative_error, 0.05);
}

TEST_F(DepthEstimatorTest, RefusesABaselineAlongTheOpticalAxis) {
  const Rigid3d world_from_key = KeyPose();
  const Rigid3d world_from_other(world_from_key.rotation, world_from_key * Eigen::Vector3d(0.02, 0, 0.3));
  const cv::Mat gray(480, 640, CV_8UC1, cv::Scalar(128));
  auto depth = DepthEstimator().Estimate(gray, gray, world_from_other.Inverse() * world_from_key, *camera_);
  ASSERT_FALSE(depth.ok());
  EXPECT_EQ(depth.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(depth.status().message().find("optical axis"), std::string::npos) << depth.status();
  // No baseline at all.
  depth = DepthEstimator().Estimate(gray, gray, Rigid3d(), *camera_);
  EXPECT_EQ(depth.status().code(), absl::StatusCode::kFailedPrecondition);
}

TEST_F(DepthEstimatorTest, BadInputNamesTheArgument) {
  const cv::Mat gray(480, 640, CV_8UC1, cv::Scalar(128)), small(240, 320, CV_8UC1), color(480, 640, CV_8UC3);
  const Rigid3d sideways(Eigen::Quaterniond::Identity(), Eigen::Vector3d(-0.2, 0, 0));
  EXPECT_EQ(ErrorField(DepthEstimator().Estimate(small, gray, sideways, *camera_).status()), "key_gray");
  EXPECT_EQ(ErrorField(DepthEstimator().Estimate(gray, color, sideways, *camera_).status()), "other_gray");
  const Rigid3d nan(Eigen::Quaterniond::Identity(), Eigen::Vector3d(NAN, 0, 0));
  EXPECT_EQ(ErrorField(DepthEstimator().Estimate(gray, gray, nan, *camera_).status()), "other_from_key");

  DepthEstimatorOptions options;
  options.num_disparities = 40;
  EXPECT_EQ(ErrorField(options.Check()), "num_disparities");
  options = {};
  options.block_size = 4;
  EXPECT_EQ(ErrorField(options.Check()), "block_size");
  options = {};
  options.matcher = "census";
  EXPECT_EQ(ErrorField(options.Check()), "matcher");
}

}  // namespace
}  // namespace marrt
