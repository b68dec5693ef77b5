// Tests of the synthetic scene renderer: exact projection (pixel-centre convention, metric depth
// against an analytic ray cast), determinism, camera paths, texture richness, options, output
// files, and the headless EGL context it runs on.
#include <GLES3/gl3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <thread>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "server/core/camera/calibration_io.h"
#include "server/core/register/egl_context.h"
#include "server/core/util/field_error.h"
#include "server/core/util/trajectory_io.h"
#include "tools/synth/camera_shutter.h"
#include "tools/synth/gl_scene_renderer.h"
#include "tools/synth/image_degradation.h"
#include "tools/synth/scenario.h"
#include "tools/synth/scene.h"
#include "tools/synth/sequence_writer.h"
#include "tools/synth/street_scene.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt::synth {
namespace {

using ::testing::HasSubstr;

constexpr double kPi = 3.14159265358979323846;
constexpr Scenario kScenarios[] = {Scenario::kOrbit, Scenario::kHandheld, Scenario::kForward, Scenario::kRotation};

std::unique_ptr<SyntheticSequence> MakeSequence(const SynthOptions& options) {
  auto seq = SyntheticSequence::Create(options);
  EXPECT_TRUE(seq.ok()) << seq.status();
  return seq.ok() ? std::move(*seq) : nullptr;
}

SynthFrame MustRender(SyntheticSequence& seq, int index) {
  auto frame = seq.Render(index);
  EXPECT_TRUE(frame.ok()) << frame.status();
  return frame.ok() ? *frame : SynthFrame();
}

// World-frame ray through OpenCV pixel coordinate (u, v), scaled so that its camera z is 1:
// the hit's t is then the depth along the optical axis.
Eigen::Vector3d RayThroughPixel(const CameraIntrinsics& k, const Rigid3d& world_from_cam, double u, double v) {
  return world_from_cam.rotation * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
}

Eigen::Vector2d Project(const CameraIntrinsics& k, const Rigid3d& world_from_cam, const Eigen::Vector3d& x_world,
                        double* z = nullptr) {
  const Eigen::Vector3d x_cam = world_from_cam.Inverse() * x_world;
  if (z != nullptr) *z = x_cam.z();
  return {k.fx * x_cam.x() / x_cam.z() + k.cx, k.fy * x_cam.y() / x_cam.z() + k.cy};
}

struct DepthCheck {
  int checked = 0, floor_checked = 0;
  double max_error_m = 0.0, max_floor_error_m = 0.0, sum_error_m = 0.0;
};

// Compares rendered depth with the analytic ray cast at every pixel centre whose neighbourhood
// (+-0.05 px) sees one quad only (at silhouette edges the rasteriser's tie rule may pick either).
DepthCheck CheckDepthAgainstRayCast(const Scene& scene, const CameraIntrinsics& k, const Rigid3d& world_from_cam,
                                    const cv::Mat& depth_m) {
  DepthCheck out;
  const Eigen::Vector3d origin = world_from_cam.translation;
  const double offsets[5][2] = {{0, 0}, {0.05, 0}, {-0.05, 0}, {0, 0.05}, {0, -0.05}};
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      std::optional<RayHit> centre;
      bool single_quad = true;
      for (const auto& o : offsets) {
        const auto hit = scene.RayCast(origin, RayThroughPixel(k, world_from_cam, u + o[0], v + o[1]));
        if (!hit || (centre && hit->quad != centre->quad)) {
          single_quad = false;
          break;
        }
        if (!centre) centre = hit;
      }
      if (!single_quad) continue;
      const double error = std::abs(depth_m.at<float>(v, u) - centre->t);
      const SceneQuad& q = scene.quads[centre->quad];
      ++out.checked;
      out.sum_error_m += error;
      out.max_error_m = std::max(out.max_error_m, error);
      if (q.Normal().z() > 0.999 && std::abs(q.origin.z()) < 1e-12) {
        ++out.floor_checked;
        out.max_floor_error_m = std::max(out.max_floor_error_m, error);
      }
    }
  }
  return out;
}

// Per-frame translation (m) and rotation (deg) steps of a trajectory.
struct Motion {
  double mean_step_m = 0.0, max_step_m = 0.0, mean_step_deg = 0.0, max_step_deg = 0.0;
  double max_accel_m = 0.0, max_accel_deg = 0.0;  // second differences
};

Motion MeasureMotion(const std::vector<Rigid3d>& poses) {
  Motion m;
  const int n = static_cast<int>(poses.size());
  for (int i = 1; i < n; ++i) {
    const double step = (poses[i].translation - poses[i - 1].translation).norm();
    const double deg = RotationAngleDeg(poses[i - 1].rotation, poses[i].rotation);
    m.mean_step_m += step / (n - 1);
    m.mean_step_deg += deg / (n - 1);
    m.max_step_m = std::max(m.max_step_m, step);
    m.max_step_deg = std::max(m.max_step_deg, deg);
    if (i + 1 < n) {
      const Eigen::Vector3d accel = poses[i + 1].translation - 2.0 * poses[i].translation + poses[i - 1].translation;
      m.max_accel_m = std::max(m.max_accel_m, accel.norm());
      // Change of the relative rotation from one step to the next.
      const Eigen::Quaterniond d0 = poses[i - 1].rotation.conjugate() * poses[i].rotation;
      const Eigen::Quaterniond d1 = poses[i].rotation.conjugate() * poses[i + 1].rotation;
      m.max_accel_deg = std::max(m.max_accel_deg, RotationAngleDeg(d0, d1));
    }
  }
  return m;
}

std::vector<Rigid3d> ScenarioPoses(Scenario scenario, const Scene& scene, uint64_t seed, int frames) {
  std::vector<Rigid3d> poses;
  poses.reserve(frames);
  for (int i = 0; i < frames; ++i) poses.push_back(ScenarioWorldFromCam(scenario, scene, seed, i, frames));
  return poses;
}

TEST(SynthIntrinsics, SixtyDegreeHorizontalFovAndCentredPrincipalPoint) {
  const CameraIntrinsics k = SynthIntrinsics(640, 480);
  EXPECT_NEAR(k.fx, 320.0 / std::tan(30.0 * kPi / 180.0), 1e-9);
  EXPECT_EQ(k.fx, k.fy);
  EXPECT_EQ(k.cx, 320.0);
  EXPECT_EQ(k.cy, 240.0);
  EXPECT_FALSE(k.HasDistortion());
  EXPECT_TRUE(k.Check().ok());
}

TEST(EglContext, StartsOpenGlEs3AndHandsOverBetweenThreads) {
  auto first = EglContext::Create();
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_FALSE((*first)->Renderer().empty());
  EXPECT_FALSE((*first)->Platform().empty());
  EXPECT_THAT((*first)->Version(), HasSubstr("OpenGL ES 3"));
  EXPECT_TRUE((*first)->HasGlExtension("GL_EXT_color_buffer_float"));
  EXPECT_FALSE((*first)->HasGlExtension("GL_EXT_color_buffer"));  // whole names only

  // Current here, so another thread cannot take it until it is released.
  absl::Status elsewhere;
  std::thread([&] { elsewhere = (*first)->MakeCurrent(); }).join();
  EXPECT_FALSE(elsewhere.ok());
  EXPECT_THAT(elsewhere.message(), HasSubstr("EGL_BAD_ACCESS"));
  ASSERT_TRUE((*first)->Release().ok());
  std::thread([&] {
    elsewhere = (*first)->MakeCurrent();
    if (elsewhere.ok()) elsewhere = (*first)->Release();
  }).join();
  EXPECT_TRUE(elsewhere.ok()) << elsewhere;

  // A second context on the same display outlives the first (the display is reference-counted).
  auto second = EglContext::Create();
  ASSERT_TRUE(second.ok()) << second.status();
  first->reset();
  ASSERT_TRUE((*second)->MakeCurrent().ok());
  EXPECT_STREQ(reinterpret_cast<const char*>(glGetString(GL_RENDERER)), (*second)->Renderer().c_str());
}

// MARRT_EGL_PLATFORM picks one platform; the EGL device path (NVIDIA's headless one) also runs on
// Mesa, which exposes a software device.
TEST(EglContext, PlatformCanBeForcedAndUnknownOnesAreRejected) {
  const char* saved = std::getenv("MARRT_EGL_PLATFORM");
  const std::string restore = saved != nullptr ? saved : "";
  setenv("MARRT_EGL_PLATFORM", "teapot", 1);
  const auto bad = EglContext::Create();
  EXPECT_FALSE(bad.ok());
  EXPECT_THAT(bad.status().message(), HasSubstr("surfaceless, device, default"));
  setenv("MARRT_EGL_PLATFORM", "device", 1);
  const auto device = EglContext::Create();
  if (restore.empty()) {
    unsetenv("MARRT_EGL_PLATFORM");
  } else {
    setenv("MARRT_EGL_PLATFORM", restore.c_str(), 1);
  }
  if (!device.ok()) GTEST_SKIP() << "no EGL device platform here: " << device.status();
  EXPECT_EQ((*device)->Platform(), "device");
  EXPECT_THAT((*device)->Version(), HasSubstr("OpenGL ES 3"));
}

// The pixel-centre convention, checked on the anti-aliased colour image: a white rectangle on
// black must cover exactly the area of its projected polygon, centred exactly on the polygon's
// centroid (a half-pixel slip would move the centroid by 0.5 px), for off-centre intrinsics
// and a rotated camera.
TEST(GlSceneRenderer, AntiAliasedCoverageMatchesTheProjectedPolygon) {
  CameraIntrinsics k;
  k.width = 320;
  k.height = 240;
  k.fx = 310.0;
  k.fy = 290.0;
  k.cx = 157.3;
  k.cy = 121.8;
  const Rigid3d world_from_cam(Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1.0, -0.3).normalized())),
                               Eigen::Vector3d(0.3, -0.2, 0.5));
  Scene scene;
  SceneQuad quad;
  const Eigen::Vector3d u = Eigen::Vector3d(0.9, 0.15, 0.3), n = Eigen::Vector3d(0.1, 0.2, -1.0).normalized();
  quad.u_edge = world_from_cam.rotation * u;
  quad.v_edge = world_from_cam.rotation * (0.7 * u.cross(n).normalized());
  quad.origin = world_from_cam * Eigen::Vector3d(-0.35, -0.3, 2.2);
  quad.texture = cv::Mat(8, 8, CV_8UC3, cv::Scalar(255, 255, 255));
  scene.quads.push_back(quad);

  auto renderer = GlSceneRenderer::Create(scene, k);
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  auto view = (*renderer)->Render(world_from_cam);
  ASSERT_TRUE(view.ok()) << view.status();

  // Analytic polygon (shoelace) in OpenCV pixel coordinates.
  const Eigen::Vector3d corners[4] = {quad.origin, quad.origin + quad.u_edge, quad.origin + quad.u_edge + quad.v_edge,
                                      quad.origin + quad.v_edge};
  Eigen::Vector2d p[4];
  for (int i = 0; i < 4; ++i) {
    p[i] = Project(k, world_from_cam, corners[i]);
    ASSERT_TRUE(p[i].x() > 2 && p[i].y() > 2 && p[i].x() < k.width - 3 && p[i].y() < k.height - 3) << p[i].transpose();
  }
  double area2 = 0.0, perimeter = 0.0;
  Eigen::Vector2d centroid6a = Eigen::Vector2d::Zero();
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& a = p[i];
    const Eigen::Vector2d& b = p[(i + 1) % 4];
    const double cross = a.x() * b.y() - b.x() * a.y();
    area2 += cross;
    centroid6a += (a + b) * cross;
    perimeter += (b - a).norm();
  }
  const double area = std::abs(area2) / 2.0;
  const Eigen::Vector2d centroid = centroid6a / (3.0 * area2);

  // Rendered coverage: each pixel's grey level is the covered fraction of its unit square
  // centred on (i, j).
  double sum = 0.0;
  Eigen::Vector2d moment = Eigen::Vector2d::Zero();
  for (int v = 0; v < k.height; ++v) {
    for (int i = 0; i < k.width; ++i) {
      const double w = view->bgr.at<cv::Vec3b>(v, i)[1] / 255.0;
      sum += w;
      moment += w * Eigen::Vector2d(i, v);
    }
  }
  std::printf("coverage %.2f px^2 vs polygon %.2f px^2 (perimeter %.0f px); centroid off by %.4f px\n", sum, area,
              perimeter, (moment / sum - centroid).norm());
  ASSERT_GT(area, 5000.0);  // a sizeable polygon, well inside the image
  EXPECT_NEAR(sum, area, 0.02 * perimeter) << "area " << area << " perimeter " << perimeter;
  EXPECT_NEAR((moment / sum - centroid).norm(), 0.0, 0.02)
      << "rendered centroid " << (moment / sum).transpose() << " analytic " << centroid.transpose();

  // Depth inside the rectangle is the analytic plane depth.
  const DepthCheck depth = CheckDepthAgainstRayCast(scene, k, world_from_cam, view->depth_m);
  EXPECT_GT(depth.checked, 5000);
  EXPECT_LT(depth.max_error_m, 1e-4);
  EXPECT_EQ(view->depth_m.at<float>(0, 0), 0.0f);  // no surface
}

TEST(SyntheticSequence, DepthEqualsTheAnalyticRayCastEverywhere) {
  SynthOptions options;
  options.width = 320;
  options.height = 240;
  auto seq = MakeSequence(options);
  ASSERT_NE(seq, nullptr);
  for (int index : {0, 77}) {
    const SynthFrame frame = MustRender(*seq, index);
    ASSERT_EQ(frame.depth_m.type(), CV_32F);
    const DepthCheck check =
        CheckDepthAgainstRayCast(seq->scene(), seq->intrinsics(), frame.world_from_cam, frame.depth_m);
    std::printf("frame %d: %d pixels checked (%d floor), mean |dz| %.3g mm, max %.3g mm (floor %.3g mm)\n", index,
                check.checked, check.floor_checked, 1e3 * check.sum_error_m / check.checked, 1e3 * check.max_error_m,
                1e3 * check.max_floor_error_m);
    EXPECT_GT(check.checked, 0.9 * options.width * options.height);
    EXPECT_GT(check.floor_checked, 0.1 * options.width * options.height);
    EXPECT_LT(check.max_floor_error_m, 1e-3);
    EXPECT_LT(check.max_error_m, 1e-3);
  }
}

// The depth of one frame, lifted to the world with its pose, lands on the scene's surfaces as
// seen from another frame: the points visible from frame b are where b's ray cast finds them.
TEST(SyntheticSequence, DepthUnprojectsToPointsThatReprojectIntoAnotherFrame) {
  SynthOptions options;
  options.width = 160;
  options.height = 120;
  options.scenario = "handheld";
  auto seq = MakeSequence(options);
  ASSERT_NE(seq, nullptr);
  const SynthFrame a = MustRender(*seq, 10), b = MustRender(*seq, 40);
  const CameraIntrinsics& k = seq->intrinsics();
  int visible = 0;
  double max_error_m = 0.0;
  for (int v = 0; v < a.depth_m.rows; v += 2) {
    for (int u = 0; u < a.depth_m.cols; u += 2) {
      const double z = a.depth_m.at<float>(v, u);
      const Eigen::Vector3d x_world = a.world_from_cam.translation + z * RayThroughPixel(k, a.world_from_cam, u, v);
      double z_b = 0.0;
      const Eigen::Vector2d p = Project(k, b.world_from_cam, x_world, &z_b);
      if (z_b <= 0.0 || p.x() < 0 || p.y() < 0 || p.x() > k.width - 1 || p.y() > k.height - 1) continue;
      const auto hit =
          seq->scene().RayCast(b.world_from_cam.translation, RayThroughPixel(k, b.world_from_cam, p.x(), p.y()));
      ASSERT_TRUE(hit.has_value());
      if (hit->t < z_b - 0.01) continue;  // occluded in b
      ++visible;
      max_error_m = std::max(max_error_m, std::abs(hit->t - z_b));
    }
  }
  EXPECT_GT(visible, 2000);
  EXPECT_LT(max_error_m, 1e-3);
}

TEST(SyntheticSequence, SameOptionsRenderIdenticalBytesAndSeedsDiffer) {
  SynthOptions options;
  options.width = 160;
  options.height = 120;
  options.noise_sigma = 2.0;
  auto one = MakeSequence(options);
  auto two = MakeSequence(options);
  options.seed = 2;
  auto other = MakeSequence(options);
  ASSERT_TRUE(one && two && other);
  const SynthFrame a = MustRender(*one, 7), a_again = MustRender(*one, 7), b = MustRender(*two, 7);
  const SynthFrame c = MustRender(*other, 7), a_next = MustRender(*one, 8);
  for (const SynthFrame* f : {&a_again, &b}) {
    EXPECT_EQ(cv::norm(a.image, f->image, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(a.depth_m, f->depth_m, cv::NORM_INF), 0.0);
    EXPECT_EQ(a.world_from_cam.translation, f->world_from_cam.translation);
  }
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_L1) / a.image.total(), 20.0);
  EXPECT_GT((a.world_from_cam.translation - c.world_from_cam.translation).norm(), 0.5);
  EXPECT_GT(cv::norm(a.image, a_next.image, cv::NORM_L1), 0.0);
}

TEST(SyntheticSequence, NoiseHasTheRequestedSigmaAndBlurIsGaussian) {
  SynthOptions options;
  options.width = 160;
  options.height = 120;
  options.scenario = "rotation";
  auto seq = MakeSequence(options);
  ASSERT_NE(seq, nullptr);
  const cv::Mat clean = MustRender(*seq, 3).image;

  // The degradation is what SyntheticSequence applies (with the frame's own noise seed).
  const cv::Mat noisy = DegradeImage(clean, 0.0, 4.0, 99);
  EXPECT_EQ(cv::norm(noisy, DegradeImage(clean, 0.0, 4.0, 99), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(noisy, DegradeImage(clean, 0.0, 4.0, 100), cv::NORM_L1), 0.0);
  double sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (int r = 0; r < clean.rows; ++r) {
    for (int c = 0; c < clean.cols * 3; ++c) {
      const int v = clean.ptr<uchar>(r)[c];
      if (v < 20 || v > 235) continue;  // away from clipping
      const double d = noisy.ptr<uchar>(r)[c] - v;
      sum += d;
      sum2 += d * d;
      ++n;
    }
  }
  const double mean = sum / n;
  EXPECT_NEAR(mean, 0.0, 0.1);
  EXPECT_NEAR(std::sqrt(sum2 / n - mean * mean), std::sqrt(4.0 * 4.0 + 1.0 / 12.0), 0.15);  // + rounding

  cv::Mat reference;
  cv::GaussianBlur(clean, reference, cv::Size(0, 0), 1.5);
  EXPECT_LE(cv::norm(DegradeImage(clean, 1.5, 0.0, 1), reference, cv::NORM_INF), 1.0);

  options.noise_sigma = 4.0;
  options.blur_sigma = 1.5;
  auto degraded = MakeSequence(options);
  ASSERT_NE(degraded, nullptr);
  cv::Mat lap_clean, lap_degraded;
  cv::Laplacian(clean, lap_clean, CV_32F);
  cv::Laplacian(MustRender(*degraded, 3).image, lap_degraded, CV_32F);
  EXPECT_LT(cv::norm(lap_degraded), 0.5 * cv::norm(lap_clean));
}

TEST(SyntheticSequence, RenderRejectsIndicesOutsideTheSequence) {
  SynthOptions options;
  options.width = 32;
  options.height = 24;
  options.frames = 3;
  auto seq = MakeSequence(options);
  ASSERT_NE(seq, nullptr);
  EXPECT_EQ(seq->num_frames(), 3);
  EXPECT_EQ(seq->Render(3).status().code(), absl::StatusCode::kOutOfRange);
  EXPECT_EQ(seq->Render(-1).status().code(), absl::StatusCode::kOutOfRange);
  const Trajectory gt = seq->GroundTruth();
  ASSERT_EQ(gt.size(), 3u);
  EXPECT_DOUBLE_EQ(gt[2].timestamp_s, 2.0 / 30.0);
  const SynthFrame f = MustRender(*seq, 2);
  EXPECT_EQ(f.index, 2);
  EXPECT_DOUBLE_EQ(f.timestamp_s, gt[2].timestamp_s);
  EXPECT_EQ(f.image.type(), CV_8UC3);
  EXPECT_EQ(f.image.size(), cv::Size(32, 24));
}

TEST(Scenario, EveryPathIsFiniteSmoothInsideTheRoomAndAimsAtTheScene) {
  for (uint64_t seed : {1, 2, 3, 12345}) {
    const Scene scene = BuildSceneGeometry(seed);
    const CameraIntrinsics k = SynthIntrinsics(640, 480);
    for (Scenario scenario : kScenarios) {
      SCOPED_TRACE(testing::Message() << ScenarioName(scenario) << " seed " << seed);
      const std::vector<Rigid3d> poses = ScenarioPoses(scenario, scene, seed, 120);
      for (const Rigid3d& p : poses) {
        ASSERT_TRUE(p.translation.allFinite() && p.rotation.coeffs().allFinite());
        ASSERT_NEAR(p.rotation.norm(), 1.0, 1e-9);
        EXPECT_LT(p.translation.head<2>().lpNorm<Eigen::Infinity>(), scene.room_half_extent_m - 0.5);
        EXPECT_GT(p.translation.z(), 0.5);
        EXPECT_LT(p.translation.z(), scene.room_height_m - 0.5);
        double z = 0.0;
        const Eigen::Vector2d c = Project(k, p, scene.look_at, &z);
        EXPECT_GT(z, 1.0);
        EXPECT_TRUE(c.x() > 0 && c.x() < k.width && c.y() > 0 && c.y() < k.height) << c.transpose();
        // Nothing right in front of the lens.
        const auto ahead = scene.RayCast(p.translation, p.rotation * Eigen::Vector3d::UnitZ());
        ASSERT_TRUE(ahead.has_value());
        EXPECT_GT(ahead->t, 0.5);
      }
      const Motion m = MeasureMotion(poses);
      EXPECT_LT(m.max_step_m, 0.08);
      EXPECT_LT(m.max_step_deg, 2.0);
      EXPECT_LT(m.max_accel_m, 0.01);
      EXPECT_LT(m.max_accel_deg, scenario == Scenario::kHandheld ? 1.0 : 0.5);  // handheld shakes by design
      if (seed == 1) {
        std::printf(
            "%-9s step mean %.1f mm max %.1f mm, rotation mean %.2f deg max %.2f deg, accel max %.1f mm %.2f deg\n",
            ScenarioName(scenario), 1e3 * m.mean_step_m, 1e3 * m.max_step_m, m.mean_step_deg, m.max_step_deg,
            1e3 * m.max_accel_m, m.max_accel_deg);
      }
    }
  }
}

TEST(Scenario, PerFrameMotionIsInTheHandHeldRange) {
  for (uint64_t seed : {1, 2, 3}) {
    SCOPED_TRACE(testing::Message() << "seed " << seed);
    const Scene scene = BuildSceneGeometry(seed);
    const Motion orbit = MeasureMotion(ScenarioPoses(Scenario::kOrbit, scene, seed, 120));
    EXPECT_GT(orbit.mean_step_m, 0.02);
    EXPECT_LT(orbit.mean_step_m, 0.06);
    EXPECT_GT(orbit.mean_step_deg, 0.4);
    EXPECT_LT(orbit.mean_step_deg, 1.2);
    const Motion handheld = MeasureMotion(ScenarioPoses(Scenario::kHandheld, scene, seed, 120));
    EXPECT_GT(handheld.mean_step_m, 0.004);
    EXPECT_LT(handheld.mean_step_m, 0.02);
    EXPECT_GT(handheld.mean_step_deg, 0.3);
    EXPECT_LT(handheld.mean_step_deg, 1.5);
    const Motion forward = MeasureMotion(ScenarioPoses(Scenario::kForward, scene, seed, 120));
    EXPECT_GT(forward.mean_step_m, 0.015);
    EXPECT_LT(forward.mean_step_m, 0.05);
    const Motion rotation = MeasureMotion(ScenarioPoses(Scenario::kRotation, scene, seed, 120));
    EXPECT_EQ(rotation.max_step_m, 0.0);  // a fixed centre, by design
    EXPECT_GT(rotation.mean_step_deg, 0.2);
    EXPECT_LT(rotation.mean_step_deg, 1.2);
  }
}

TEST(Scenario, TranslatingPathsGiveABaselineWithinTwentyFrames) {
  for (uint64_t seed : {1, 2, 3, 4, 5}) {
    const Scene scene = BuildSceneGeometry(seed);
    for (Scenario scenario : {Scenario::kOrbit, Scenario::kHandheld, Scenario::kForward}) {
      const double baseline = (ScenarioWorldFromCam(scenario, scene, seed, 20, 120).translation -
                               ScenarioWorldFromCam(scenario, scene, seed, 0, 120).translation)
                                  .norm();
      EXPECT_GT(baseline, 0.1) << ScenarioName(scenario) << " seed " << seed;
    }
  }
}

TEST(Scenario, ParseListsTheValidNames) {
  for (Scenario s : kScenarios) EXPECT_EQ(ParseScenario(ScenarioName(s)).value(), s);
  const absl::Status st = ParseScenario("spiral").status();
  EXPECT_EQ(ErrorField(st), "scenario");
  EXPECT_THAT(st.message(), HasSubstr("spiral"));
  EXPECT_THAT(st.message(), HasSubstr("orbit, handheld, forward, rotation, drive, loop"));
}

// Texture rich enough for a corner tracker, all over the image, in every path.
TEST(SyntheticSequence, EveryScenarioHasCornersAllOverTheImage) {
  for (Scenario scenario : kScenarios) {
    SynthOptions options;
    options.scenario = ScenarioName(scenario);
    auto seq = MakeSequence(options);
    ASSERT_NE(seq, nullptr);
    for (int index : {0, 119}) {
      SCOPED_TRACE(testing::Message() << options.scenario << " frame " << index);
      const auto start = std::chrono::steady_clock::now();
      const SynthFrame frame = MustRender(*seq, index);
      const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
      cv::Mat grey;
      cv::cvtColor(frame.image, grey, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> corners;
      cv::goodFeaturesToTrack(grey, corners, 3000, 0.01, 7);
      int cells[4][4] = {};
      for (const auto& c : corners)
        ++cells[std::min(3, int(c.y * 4 / grey.rows))][std::min(3, int(c.x * 4 / grey.cols))];
      int emptiest = 1 << 30;
      for (const auto& row : cells) emptiest = std::min(emptiest, *std::min_element(row, row + 4));
      double nearest_m = 0.0, farthest_m = 0.0;
      cv::minMaxLoc(frame.depth_m, &nearest_m, &farthest_m);
      std::printf("%-9s frame %3d: %zu corners, fewest in a 4x4 cell %d, depth %.2f-%.2f m, render %.0f ms\n",
                  options.scenario.c_str(), index, corners.size(), emptiest, nearest_m, farthest_m, ms);
      EXPECT_GE(corners.size(), 300u);
      EXPECT_GE(emptiest, 8);
      EXPECT_EQ(cv::countNonZero(frame.depth_m > 0.0f), static_cast<int>(frame.depth_m.total()));  // closed room
    }
  }
}

TEST(SynthOptions, CheckNamesTheBadField) {
  EXPECT_TRUE(SynthOptions().Check().ok());
  const struct {
    const char* field;
    std::function<void(SynthOptions&)> spoil;
  } cases[] = {
      {"scenario", [](SynthOptions& o) { o.scenario = "spiral"; }},
      {"frames", [](SynthOptions& o) { o.frames = 0; }},
      {"width", [](SynthOptions& o) { o.width = 8; }},
      {"height", [](SynthOptions& o) { o.height = 100000; }},
      {"noise_sigma", [](SynthOptions& o) { o.noise_sigma = -1.0; }},
      {"blur_sigma", [](SynthOptions& o) { o.blur_sigma = std::nan(""); }},
      {"fps", [](SynthOptions& o) { o.fps = 0.0; }},
      {"supersample", [](SynthOptions& o) { o.supersample = 2; }},
      {"shutter_readout", [](SynthOptions& o) { o.shutter.readout = -0.1; }},
      {"exposure_swing", [](SynthOptions& o) { o.exposure_swing = std::nan(""); }},
  };
  for (const auto& c : cases) {
    SynthOptions options;
    c.spoil(options);
    const absl::Status st = options.Check();
    EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << c.field;
    EXPECT_EQ(ErrorField(st), c.field);
    EXPECT_THAT(st.message(), HasSubstr(c.field));
    EXPECT_FALSE(SyntheticSequence::Create(options).ok());
  }
  SynthOptions options;
  options.scenario = "spiral";
  EXPECT_THAT(options.Check().message(), HasSubstr("orbit, handheld, forward, rotation, drive, loop"));
}

TEST(SequenceWriter, WritesImagesMillimetreDepthTrajectoryAndCalibration) {
  SynthOptions options;
  options.width = 64;
  options.height = 48;
  options.frames = 3;
  options.fps = 10.0;
  auto seq = MakeSequence(options);
  ASSERT_NE(seq, nullptr);
  const std::filesystem::path dir = std::filesystem::path(testing::TempDir()) / "marrt_synth_writer_test";
  std::filesystem::remove_all(dir);
  std::vector<int> progress;
  ASSERT_TRUE(WriteSequence(*seq, dir.string(), [&](int done, int total) {
                EXPECT_EQ(total, 3);
                progress.push_back(done);
              }).ok());
  EXPECT_EQ(progress, (std::vector<int>{1, 2, 3}));

  for (int i = 0; i < 3; ++i) {
    const SynthFrame frame = MustRender(*seq, i);
    const cv::Mat image = cv::imread((dir / "images" / FrameFileName(i)).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat depth = cv::imread((dir / "depth" / FrameFileName(i)).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty() || depth.empty()) << i;
    EXPECT_EQ(cv::norm(image, frame.image, cv::NORM_INF), 0.0);
    ASSERT_EQ(depth.type(), CV_16U);
    for (int r = 0; r < depth.rows; ++r) {
      for (int c = 0; c < depth.cols; ++c) {
        ASSERT_EQ(depth.at<uint16_t>(r, c), std::lround(frame.depth_m.at<float>(r, c) * 1000.0));
      }
    }
  }
  EXPECT_EQ(FrameFileName(42), "000042.png");
  EXPECT_TRUE(std::filesystem::exists(dir / "images" / "000000.png"));

  const auto trajectory = ReadTumTrajectory((dir / "groundtruth.tum").string());
  ASSERT_TRUE(trajectory.ok()) << trajectory.status();
  const Trajectory gt = seq->GroundTruth();
  ASSERT_EQ(trajectory->size(), gt.size());
  for (size_t i = 0; i < gt.size(); ++i) {
    EXPECT_NEAR((*trajectory)[i].timestamp_s, i / 10.0, 1e-6);
    EXPECT_LT(((*trajectory)[i].world_from_cam.translation - gt[i].world_from_cam.translation).norm(), 1e-6);
    EXPECT_LT(RotationAngleDeg((*trajectory)[i].world_from_cam.rotation, gt[i].world_from_cam.rotation), 1e-4);
  }
  const auto calibration = ReadCalibrationYaml((dir / "calibration.yaml").string());
  ASSERT_TRUE(calibration.ok()) << calibration.status();
  EXPECT_EQ(calibration->width, 64);
  EXPECT_DOUBLE_EQ(calibration->fx, seq->intrinsics().fx);
  EXPECT_DOUBLE_EQ(calibration->cx, 32.0);
  EXPECT_FALSE(calibration->HasDistortion());

  cv::Mat depth_m(1, 4, CV_32F);
  depth_m.at<float>(0) = 0.0f;
  depth_m.at<float>(1) = 1.2344f;
  depth_m.at<float>(2) = 70.0f;
  depth_m.at<float>(3) = std::nanf("");
  const cv::Mat mm = DepthToMillimetres(depth_m);
  EXPECT_EQ(mm.at<uint16_t>(0), 0);
  EXPECT_EQ(mm.at<uint16_t>(1), 1234);
  EXPECT_EQ(mm.at<uint16_t>(2), 65535);
  EXPECT_EQ(mm.at<uint16_t>(3), 0);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace marrt::synth

namespace marrt::synth {
namespace {

// The drive: 1.65 m up in the right lane of the street, slowing for the turn, and the turn is 90
// degrees to the left.
TEST(Scenario, DriveFollowsTheStreetAndSlowsForTheTurn) {
  const Scene scene = BuildScenarioGeometry(Scenario::kDrive, 1);
  const StreetPath& street = DefaultStreet();
  const std::vector<Rigid3d> poses = ScenarioPoses(Scenario::kDrive, scene, 1, 51);
  double straight_step = 0.0, turn_step = 1e9;
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& c = poses[i].translation;
    EXPECT_NEAR(c.z(), 1.65, 0.03);
    EXPECT_NEAR(street.Distance(c.head<2>(), 0.0, 0.0), 1.8, 0.3) << "frame " << i;  // the right lane
    const auto ahead = scene.RayCast(c, poses[i].rotation * Eigen::Vector3d::UnitZ());
    ASSERT_TRUE(ahead.has_value()) << "frame " << i;  // the road ahead, pitched 2 degrees down
    EXPECT_GT(ahead->t, 10.0);
    if (i == 0) continue;
    const double step = (c - poses[i - 1].translation).norm();
    if (i < 5) straight_step = std::max(straight_step, step);
    if (i > 20 && i < 26) turn_step = std::min(turn_step, step);
  }
  EXPECT_GT(straight_step, 1.2);
  EXPECT_LT(turn_step, 0.6 * straight_step);
  const Eigen::Vector3d first = poses.front().rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d last = poses.back().rotation * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR(std::atan2(last.y(), last.x()) - std::atan2(first.y(), first.x()), M_PI / 2, 0.05);
  // Between frames the path is continuous: half a frame on is half way there.
  const Rigid3d half = ScenarioWorldFromCamAt(Scenario::kDrive, scene, 1, 2.5, 51);
  EXPECT_NEAR((half.translation - 0.5 * (poses[2].translation + poses[3].translation)).norm(), 0.0, 0.02);
}

// The loop: round the cluster facing out, then on for a fifth of a turn; the last fifth sees the
// first views again (the same place and heading 250 frames on, of 300), and half way round
// nothing of the first view is in sight.
TEST(Scenario, LoopComesBackToItsFirstViews) {
  const Scene scene = BuildScenarioGeometry(Scenario::kLoop, 1);
  const std::vector<Rigid3d> poses = ScenarioPoses(Scenario::kLoop, scene, 1, 300);
  for (size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Vector3d& c = poses[i].translation;
    EXPECT_NEAR((c - Eigen::Vector3d(scene.look_at.x(), scene.look_at.y(), c.z())).norm(), 3.8, 0.05) << i;
    const Eigen::Vector3d ahead = poses[i].rotation * Eigen::Vector3d::UnitZ();
    EXPECT_GT(ahead.head<2>().dot((c - scene.look_at).head<2>().normalized()), 0.95) << "facing out, frame " << i;
    const auto hit = scene.RayCast(c, ahead);
    ASSERT_TRUE(hit.has_value());
    EXPECT_GT(hit->t, 1.0);
  }
  for (int i = 0; i < 50; ++i) {
    EXPECT_LT((poses[i].translation - poses[i + 250].translation).norm(), 0.15) << i;
    EXPECT_LT(RotationAngleDeg(poses[i].rotation, poses[i + 250].rotation), 3.0) << i;
    EXPECT_GT(RotationAngleDeg(poses[i].rotation, poses[i + 125].rotation), 150.0) << i;
  }
  const Motion m = MeasureMotion(poses);
  EXPECT_LT(m.max_step_m, 0.15);
  EXPECT_LT(m.max_step_deg, 2.5);
}

TEST(CameraShutter, RowsWeighTheRendersTheirExposureCovers) {
  ShutterOptions rolling;
  rolling.readout = 0.8;
  const ShutterPlan plan = PlanShutter(rolling, 100);
  ASSERT_EQ(plan.offsets.size(), 9u);
  EXPECT_DOUBLE_EQ(plan.offsets.front(), -0.4);
  EXPECT_NEAR(plan.offsets[4], 0.0, 1e-12);
  for (int r = 0; r < 100; ++r) EXPECT_NEAR(cv::sum(plan.weights.row(r))[0], 1.0, 1e-5);
  // Read top to bottom: the top row sees the first render, the bottom row the last, the middle
  // row the frame's time.
  EXPECT_FLOAT_EQ(plan.weights.at<float>(0, 0), 1.0f);
  EXPECT_FLOAT_EQ(plan.weights.at<float>(99, 8), 1.0f);
  EXPECT_GT(plan.weights.at<float>(50, 4), 0.9f);

  ShutterOptions blur;
  blur.exposure = 0.5;
  const ShutterPlan global = PlanShutter(blur, 10);
  for (int m = 1; m + 1 < 9; ++m)
    EXPECT_NEAR(global.weights.at<float>(3, m), 1.0 / 8, 1e-6);  // a box over the exposure
  EXPECT_NEAR(global.weights.at<float>(3, 0), 1.0 / 16, 1e-6);

  ShutterOptions bad;
  bad.exposure = 1.5;
  EXPECT_EQ(ErrorField(bad.Check()), "shutter_exposure");
  bad = ShutterOptions();
  bad.samples = 4;
  EXPECT_EQ(ErrorField(bad.Check()), "shutter_samples");
  EXPECT_FALSE(ShutterOptions().active());
}

// With a rolling shutter the middle row is the frame's time; the top and bottom rows are not.
TEST(SyntheticSequence, RollingShutterKeepsTheMiddleRowAtTheFramesTime) {
  SynthOptions global;
  global.frames = 10;
  global.width = 160;
  global.height = 121;
  global.supersample = 1;
  SynthOptions rolling = global;
  rolling.shutter.readout = 0.9;
  auto a = MakeSequence(global), b = MakeSequence(rolling);
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  const SynthFrame ga = MustRender(*a, 5), rb = MustRender(*b, 5);
  EXPECT_EQ(cv::norm(ga.image.row(60), rb.image.row(60), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(ga.image.row(0), rb.image.row(0), cv::NORM_L1), 0.0);
  EXPECT_GT(cv::norm(ga.image.row(120), rb.image.row(120), cv::NORM_L1), 0.0);
  EXPECT_TRUE(ga.world_from_cam.translation.isApprox(rb.world_from_cam.translation));
}

TEST(ImageDegradation, ExposureGainDriftsWithinTheSwing) {
  double lo = 10.0, hi = 0.0;
  for (int i = 0; i < 600; ++i) {
    const double g = ExposureGain(7, i, 0.25);
    lo = std::min(lo, g);
    hi = std::max(hi, g);
    EXPECT_LT(std::abs(g - ExposureGain(7, i + 1, 0.25)), 0.1);  // smooth from frame to frame
  }
  EXPECT_GE(lo, 1.0 / 1.25 - 1e-9);
  EXPECT_LE(hi, 1.25 + 1e-9);
  EXPECT_LT(lo, 0.9);
  EXPECT_GT(hi, 1.1);
  EXPECT_EQ(ExposureGain(7, 3, 0.0), 1.0);
  EXPECT_EQ(ExposureGain(7, 3, 0.25), ExposureGain(7, 3, 0.25));
}

}  // namespace
}  // namespace marrt::synth
