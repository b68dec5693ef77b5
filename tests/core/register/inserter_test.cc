// Inserter (thesis 4.5.3) on a real headless EGL context: models land where K [R | t] projects
// them, the real depth hides what is behind it, the output is bit-identical run to run, and bad
// input is refused with the field named. No EGL context is a failure here, not a skip: CI has
// Mesa's llvmpipe.
#include "server/core/register/inserter.h"

#include <cmath>
#include <memory>
#include <random>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "server/core/register/jpeg_encoder.h"
#include "server/core/register/model_view.h"
#include "server/core/util/field_error.h"
#include "tools/synth/synthetic_sequence.h"

namespace marrt {
namespace {

constexpr double kNear = 0.1, kFar = 20.0;

CameraIntrinsics TestCamera() {
  CameraIntrinsics k;
  k.width = 320;
  k.height = 240;
  k.fx = 300.0;
  k.fy = 300.0;
  k.cx = 161.3;
  k.cy = 118.6;
  return k;
}

std::unique_ptr<Inserter> MakeInserter(const InserterOptions& options = {}) {
  auto inserter = Inserter::Create(TestCamera(), options);
  EXPECT_TRUE(inserter.ok()) << inserter.status();  // fails (not skips) without EGL
  return inserter.ok() ? std::move(*inserter) : nullptr;
}

// Unlit: the output colour is the vertex colour exactly.
InserterOptions Unlit() {
  InserterOptions o;
  o.ambient = 1.0;
  o.diffuse = 0.0;
  return o;
}

Eigen::Matrix4d SomeCamFromModel(double scale) {
  const Rigid3d cam_from_world(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 0.5).normalized())),
                               Eigen::Vector3d(0.1, -0.2, 0.3));
  const Rigid3d world_from_model(Eigen::Quaterniond(Eigen::AngleAxisd(-0.8, Eigen::Vector3d(0.2, -1, 1).normalized())),
                                 Eigen::Vector3d(-0.1, 0.05, 2.2));
  return GlModelView(cam_from_world, world_from_model, scale);
}

Eigen::Vector2d Project(const CameraIntrinsics& k, const Eigen::Matrix4d& cam_from_model, const Eigen::Vector3d& x) {
  const Eigen::Vector3d p = (cam_from_model * x.homogeneous()).head<3>();
  return {k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy};
}

// Fronto-parallel squares 6.5 px wide centred on whole pixels at various depths, built in the
// camera frame and expressed in the model frame of `cam_from_model`: each covers exactly the 7x7
// pixel centres around its centre, so its pixels' centroid is its centre's projection with no
// rounding at all (a half-pixel slip in the conventions would show as 0.5 px).
struct Markers {
  Mesh mesh;
  std::vector<Eigen::Vector3d> centres_model;
};

Markers MakeMarkers(const CameraIntrinsics& k, const Eigen::Matrix4d& cam_from_model) {
  Markers m;
  const Eigen::Matrix4d model_from_cam = cam_from_model.inverse();
  const int pixels[][2] = {{40, 30}, {250, 40}, {160, 120}, {60, 200}, {290, 215}, {120, 90}};
  for (int i = 0; i < 6; ++i) {
    const double z = 1.5 + 0.3 * i, u0 = pixels[i][0], v0 = pixels[i][1];
    const Eigen::Vector3f color((i + 1) * 20 / 255.0f, 200 / 255.0f, 50 / 255.0f);
    const uint32_t base = static_cast<uint32_t>(m.mesh.positions.size());
    for (const auto& [du, dv] : {std::pair{-3.25, -3.25}, {3.25, -3.25}, {3.25, 3.25}, {-3.25, 3.25}}) {
      const Eigen::Vector3d cam((u0 + du - k.cx) * z / k.fx, (v0 + dv - k.cy) * z / k.fy, z);
      m.mesh.positions.push_back((model_from_cam * cam.homogeneous()).head<3>().cast<float>());
      m.mesh.normals.push_back(Eigen::Vector3f::UnitZ());
      m.mesh.colors.push_back(color);
    }
    for (uint32_t j : {0u, 1u, 2u, 0u, 2u, 3u}) m.mesh.indices.push_back(base + j);
    const Eigen::Vector3d centre_cam((u0 - k.cx) * z / k.fx, (v0 - k.cy) * z / k.fy, z);
    m.centres_model.push_back((model_from_cam * centre_cam.homogeneous()).head<3>());
  }
  return m;
}

cv::Mat Background(const CameraIntrinsics& k) {
  cv::Mat bgr(k.height, k.width, CV_8UC3);
  for (int r = 0; r < bgr.rows; ++r) {
    for (int c = 0; c < bgr.cols; ++c) bgr.at<cv::Vec3b>(r, c) = cv::Vec3b(c % 7, 3 + r % 5, 1);
  }
  return bgr;
}

TEST(InserterTest, MarkersLandWherePinholeProjects) {
  const CameraIntrinsics k = TestCamera();
  auto inserter = MakeInserter(Unlit());
  ASSERT_NE(inserter, nullptr);
  EXPECT_FALSE(inserter->RendererName().empty());
  const Eigen::Matrix4d cam_from_model = SomeCamFromModel(1.5);
  const Markers markers = MakeMarkers(k, cam_from_model);
  ASSERT_TRUE(inserter->AddModel("markers", markers.mesh).ok());
  InsertReport report;
  const auto out = inserter->Composite(Background(k), cv::Mat(), {{"markers", cam_from_model}}, kNear, kFar, &report);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(report.models_drawn, 1);
  for (size_t i = 0; i < markers.centres_model.size(); ++i) {
    const cv::Vec3b want(50, 200, static_cast<uchar>((i + 1) * 20));
    double su = 0, sv = 0;
    int n = 0;
    for (int r = 0; r < out->rows; ++r) {
      for (int c = 0; c < out->cols; ++c) {
        if (out->at<cv::Vec3b>(r, c) == want) su += c, sv += r, ++n;
      }
    }
    const Eigen::Vector2d expected = Project(k, cam_from_model, markers.centres_model[i]);
    EXPECT_EQ(n, 49) << "marker " << i;
    EXPECT_NEAR(su / n, expected.x(), 0.05) << "marker " << i;
    EXPECT_NEAR(sv / n, expected.y(), 0.05) << "marker " << i;
  }
}

TEST(InserterTest, CubeAndAxesShowTheirColoursWhereProjected) {
  const CameraIntrinsics k = TestCamera();
  auto inserter = MakeInserter();
  ASSERT_NE(inserter, nullptr);
  ASSERT_TRUE(inserter->AddModel("axes", MakeAxes(1.0)).ok());
  ASSERT_TRUE(inserter->AddModel("cube", MakeCube(0.3)).ok());
  // Axes seen obliquely (no axis along the line of sight), the cube face-on off to the side.
  const Eigen::Matrix4d axes_pose =
      GlModelView(Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, -0.4, 0.3).normalized())),
                          Eigen::Vector3d(-0.2, 0.1, 3.0)),
                  Rigid3d(), 0.8);
  Eigen::Matrix4d cube_pose = Eigen::Matrix4d::Identity();
  cube_pose.topRightCorner<3, 1>() = Eigen::Vector3d(0.7, -0.4, 2.5);
  const cv::Mat frame(k.height, k.width, CV_8UC3, cv::Scalar(128, 128, 128));
  const auto out = inserter->Composite(frame, cv::Mat(), {{"axes", axes_pose}, {"cube", cube_pose}}, kNear, kFar);
  ASSERT_TRUE(out.ok()) << out.status();

  auto pixel = [&](const Eigen::Matrix4d& pose, const Eigen::Vector3d& x) {
    const Eigen::Vector2d uv = Project(k, pose, x);
    return out->at<cv::Vec3b>(static_cast<int>(std::lround(uv.y())), static_cast<int>(std::lround(uv.x())));
  };
  for (int a = 0; a < 3; ++a) {
    const cv::Vec3b p = pixel(axes_pose, 0.7 * Eigen::Vector3d::Unit(a));
    const int bgr_channel = 2 - a;  // x red, y green, z blue
    for (int ch = 0; ch < 3; ++ch) {
      if (ch == bgr_channel) {
        EXPECT_GT(p[ch], 60) << "axis " << a;
      } else {
        EXPECT_EQ(p[ch], 0) << "axis " << a;
      }
    }
  }
  const cv::Vec3b face = pixel(cube_pose, Eigen::Vector3d(0, 0, -0.15));  // -z faces the camera: yellow
  EXPECT_EQ(face[0], 0);
  EXPECT_GT(face[1], 60);
  EXPECT_EQ(face[1], face[2]);
  EXPECT_EQ(pixel(cube_pose, Eigen::Vector3d(0, 0.4, -0.15)), cv::Vec3b(128, 128, 128));  // beside the cube
  EXPECT_EQ(out->at<cv::Vec3b>(5, 5), cv::Vec3b(128, 128, 128));
}

// A plane z = 2 + y / 2 (camera frame) covering the whole image: depths from ~1.7 at the top to
// ~2.5 at the bottom. Its depth on the ray through pixel row v.
double PlaneDepth(const CameraIntrinsics& k, int v) { return 2.0 / (1.0 - 0.5 * (v - k.cy) / k.fy); }

Mesh TiltedPlane() {
  Mesh m;
  for (const auto& [x, y] : {std::pair{-4.0, -1.5}, {4.0, -1.5}, {4.0, 1.5}, {-4.0, 1.5}}) {
    m.positions.emplace_back(x, y, 2.0 + 0.5 * y);
    m.normals.emplace_back(0.0f, -0.5f, 1.0f);
    m.colors.emplace_back(1.0f, 1.0f, 1.0f);
  }
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// A wall at z = 2 over the left half of the image, unknown (0) on the right.
cv::Mat WallDepth(const CameraIntrinsics& k) {
  cv::Mat depth(k.height, k.width, CV_32F, cv::Scalar(0));
  depth.colRange(0, k.width / 2).setTo(2.0);
  return depth;
}

TEST(InserterTest, RealDepthHidesWhatIsBehindIt) {
  const CameraIntrinsics k = TestCamera();
  auto inserter = MakeInserter();
  ASSERT_NE(inserter, nullptr);
  ASSERT_TRUE(inserter->AddModel("plane", TiltedPlane()).ok());
  const cv::Mat frame(k.height, k.width, CV_8UC3, cv::Scalar(0, 0, 0));
  const std::vector<ModelDraw> draws = {{"plane", Eigen::Matrix4d::Identity()}};
  const cv::Mat wall = WallDepth(k);
  const auto out = inserter->Composite(frame, wall, draws, kNear, kFar);
  ASSERT_TRUE(out.ok()) << out.status();

  const double threshold = 2.0 * 1.02;  // default occlusion_tolerance
  int drawn_left = 0, hidden_left = 0, wrong = 0;
  for (int r = 0; r < k.height; ++r) {
    const double z = PlaneDepth(k, r);
    if (std::abs(z - threshold) < 0.01) continue;  // too close to call at float precision
    for (int c = 0; c < k.width; ++c) {
      const bool drawn = out->at<cv::Vec3b>(r, c) != cv::Vec3b(0, 0, 0);
      const bool want = c >= k.width / 2 || z <= threshold;
      wrong += drawn != want;
      if (c < k.width / 2) (drawn ? drawn_left : hidden_left)++;
    }
  }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(drawn_left, 5000);                                  // the top of the left half, in front of the wall
  EXPECT_GT(hidden_left, 5000);                                 // its bottom, behind
  EXPECT_NE(out->at<cv::Vec3b>(5, 10), cv::Vec3b(0, 0, 0));     // top left: z ~ 1.7 < 2
  EXPECT_EQ(out->at<cv::Vec3b>(230, 10), cv::Vec3b(0, 0, 0));   // bottom left: z ~ 2.5 > 2
  EXPECT_NE(out->at<cv::Vec3b>(230, 300), cv::Vec3b(0, 0, 0));  // bottom right: depth unknown

  // Unknown as NaN or negative is the same as 0; no map or occlusion off draws everything.
  cv::Mat nan_right = wall.clone();
  nan_right.colRange(k.width / 2, k.width).setTo(std::nan(""));
  nan_right.at<float>(0, k.width - 1) = -3.0f;
  const auto with_nan = inserter->Composite(frame, nan_right, draws, kNear, kFar);
  ASSERT_TRUE(with_nan.ok());
  EXPECT_EQ(cv::norm(*with_nan, *out, cv::NORM_INF), 0.0);
  const auto no_map = inserter->Composite(frame, cv::Mat(), draws, kNear, kFar);
  ASSERT_TRUE(no_map.ok());
  EXPECT_EQ(cv::countNonZero(no_map->reshape(1) == 0), 0);

  // A quarter-size map, sampled nearest: the wall's edge falls on a texel edge, same image.
  cv::Mat small;
  cv::resize(wall, small, cv::Size(k.width / 4, k.height / 4), 0, 0, cv::INTER_NEAREST);
  const auto from_small = inserter->Composite(frame, small, draws, kNear, kFar);
  ASSERT_TRUE(from_small.ok()) << from_small.status();
  EXPECT_EQ(cv::norm(*from_small, *out, cv::NORM_INF), 0.0);
}

// Camera z where the ray through pixel centre (u, v) first enters the model's box [lo, hi]
// (the ray's direction has z = 1 in the camera frame, so its parameter is camera z); NaN if it
// misses.
double RayBoxDepth(const CameraIntrinsics& k, const Eigen::Matrix4d& cam_from_model, const Eigen::Vector3d& lo,
                   const Eigen::Vector3d& hi, int u, int v) {
  const Eigen::Matrix4d model_from_cam = cam_from_model.inverse();
  const Eigen::Vector3d origin = model_from_cam.topRightCorner<3, 1>();
  const Eigen::Vector3d dir =
      model_from_cam.topLeftCorner<3, 3>() * Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1);
  double t0 = 0.0, t1 = INFINITY;
  for (int a = 0; a < 3; ++a) {
    const double ta = (lo[a] - origin[a]) / dir[a], tb = (hi[a] - origin[a]) / dir[a];
    t0 = std::max(t0, std::min(ta, tb));
    t1 = std::min(t1, std::max(ta, tb));
  }
  return t0 <= t1 ? t0 : std::nan("");
}

// A realistic case: a cube half sunk into the rendered room (tools/synth), occluded by the
// room's exact depth map, against a ray cast of the cube at every pixel centre.
TEST(InserterTest, RenderedRoomHidesTheSunkenHalfOfACube) {
  synth::SynthOptions so;
  so.width = 160;
  so.height = 120;
  so.frames = 1;
  so.supersample = 1;
  auto sequence = synth::SyntheticSequence::Create(so);
  ASSERT_TRUE(sequence.ok()) << sequence.status();
  auto frame = (*sequence)->Render(0);
  ASSERT_TRUE(frame.ok()) << frame.status();
  const CameraIntrinsics k = (*sequence)->intrinsics();
  auto inserter = Inserter::Create(k);
  ASSERT_TRUE(inserter.ok()) << inserter.status();
  ASSERT_TRUE((*inserter)->AddModel("cube", MakeCube(1.0)).ok());

  // Centred on the surface seen at the image centre (the cube stands on z = 0: lowered by half
  // its side), turned, a third of its depth wide.
  const double d0 = frame->depth_m.at<float>(k.height / 2, k.width / 2);
  ASSERT_GT(d0, 0.5);
  const Rigid3d cam_from_cube(Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 1, 0.3).normalized())),
                              Eigen::Vector3d((k.width / 2 - k.cx) * d0 / k.fx, (k.height / 2 - k.cy) * d0 / k.fy, d0));
  const Rigid3d centred(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, -0.5 * d0 / 3.0));
  const Eigen::Matrix4d pose = GlModelView(cam_from_cube, centred, d0 / 3.0);
  auto out = (*inserter)->Composite(frame->image, frame->depth_m, {{"cube", pose}}, kNear, kFar);
  ASSERT_TRUE(out.ok()) << out.status();

  const double factor = 1.0 + InserterOptions().occlusion_tolerance;
  const Eigen::Vector3d lo(-0.5, -0.5, 0.0), hi(0.5, 0.5, 1.0);
  int drawn = 0, hidden = 0, wrong = 0, judged = 0;
  for (int v = 1; v + 1 < k.height; ++v) {
    for (int u = 1; u + 1 < k.width; ++u) {
      const double z = RayBoxDepth(k, pose, lo, hi, u, v);
      const double real = frame->depth_m.at<float>(v, u);
      // Skip the cube's silhouette and depths too close to the threshold to call.
      bool edge = false;
      for (const auto& [du, dv] : {std::pair{-1, 0}, {1, 0}, {0, -1}, {0, 1}}) {
        edge = edge || std::isnan(RayBoxDepth(k, pose, lo, hi, u + du, v + dv)) != std::isnan(z);
      }
      if (edge || (!std::isnan(z) && std::abs(z - real * factor) < 0.01 * real)) continue;
      const bool want = !std::isnan(z) && z <= real * factor;
      const bool got = out->at<cv::Vec3b>(v, u) != frame->image.at<cv::Vec3b>(v, u);
      ++judged;
      wrong += want != got;
      if (!std::isnan(z)) (want ? drawn : hidden)++;
    }
  }
  EXPECT_GT(drawn, 300);
  EXPECT_GT(hidden, 300);
  // A drawn pixel can match the frame's colour by chance; nothing else may disagree.
  EXPECT_LE(wrong, judged / 1000) << wrong << " of " << judged;
}

TEST(InserterTest, ScissoredRegionGivesTheSamePixelsAsTheWholeFrame) {
  const CameraIntrinsics k = TestCamera();
  auto a = MakeInserter();
  ASSERT_NE(a, nullptr);
  InserterOptions full_frame;
  full_frame.scissor_to_models = false;
  auto c = MakeInserter(full_frame);
  ASSERT_NE(c, nullptr);
  for (Inserter* in : {a.get(), c.get()}) {
    ASSERT_TRUE(in->AddModel("cube", MakeCube(0.4)).ok());
    ASSERT_TRUE(in->AddModel("axes", MakeAxes(0.5)).ok());
  }
  const std::vector<ModelDraw> draws = {{"cube", SomeCamFromModel(1.0)}, {"axes", SomeCamFromModel(0.7)}};
  const cv::Mat frame = Background(k), wall = WallDepth(k);
  InsertReport report;
  const auto scissored = a->Composite(frame, wall, draws, kNear, kFar, &report);
  const auto full = c->Composite(frame, wall, draws, kNear, kFar);
  ASSERT_TRUE(scissored.ok() && full.ok());
  EXPECT_LT(report.region.area(), k.width * k.height / 4);
  EXPECT_GT(cv::norm(*scissored, frame, cv::NORM_L1), 0.0);
  EXPECT_EQ(cv::norm(*scissored, *full, cv::NORM_INF), 0.0);
}

TEST(InserterTest, SameInputGivesIdenticalBytes) {
  const CameraIntrinsics k = TestCamera();
  auto a = MakeInserter();
  auto b = MakeInserter();
  ASSERT_NE(a, nullptr);
  ASSERT_NE(b, nullptr);
  const std::vector<ModelDraw> draws = {{"cube", SomeCamFromModel(1.0)}, {"plane", Eigen::Matrix4d::Identity()}};
  for (Inserter* in : {a.get(), b.get()}) {
    ASSERT_TRUE(in->AddModel("cube", MakeCube(0.5)).ok());
    ASSERT_TRUE(in->AddModel("plane", TiltedPlane()).ok());
  }
  const cv::Mat frame = Background(k), wall = WallDepth(k);
  const auto first = a->CompositeJpeg(frame, wall, draws, kNear, kFar);
  const auto second = a->CompositeJpeg(frame, wall, draws, kNear, kFar);
  const auto other = b->CompositeJpeg(frame, wall, draws, kNear, kFar);
  ASSERT_TRUE(first.ok() && second.ok() && other.ok()) << first.status();
  EXPECT_GT(first->size(), 1000u);
  EXPECT_EQ(*first, *second);
  EXPECT_EQ(*first, *other);
  const auto m1 = a->Composite(frame, wall, draws, kNear, kFar), m2 = b->Composite(frame, wall, draws, kNear, kFar);
  ASSERT_TRUE(m1.ok() && m2.ok());
  EXPECT_EQ(cv::norm(*m1, *m2, cv::NORM_INF), 0.0);
  EXPECT_EQ(*first, *EncodeJpeg(*m1, InserterOptions().jpeg_quality));
}

TEST(InserterTest, ModelsOutOfViewLeaveTheFrameAsItIs) {
  const CameraIntrinsics k = TestCamera();
  auto inserter = MakeInserter();
  ASSERT_NE(inserter, nullptr);
  ASSERT_TRUE(inserter->AddModel("cube", MakeCube(0.5)).ok());
  Eigen::Matrix4d behind = Eigen::Matrix4d::Identity(), aside = Eigen::Matrix4d::Identity(),
                  straddling = Eigen::Matrix4d::Identity();
  behind(2, 3) = -3.0;
  aside.topRightCorner<3, 1>() = Eigen::Vector3d(10.0, 0.0, 2.0);
  straddling(2, 3) = 0.05;  // the near plane cuts it: drawn over the whole frame region
  const cv::Mat frame = Background(k);
  InsertReport report;
  auto out = inserter->Composite(frame, cv::Mat(), {{"cube", behind}, {"cube", aside}}, kNear, kFar, &report);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(report.models_outside, 2);
  EXPECT_TRUE(report.region.empty());
  EXPECT_EQ(cv::norm(*out, frame, cv::NORM_INF), 0.0);
  out = inserter->Composite(frame, cv::Mat(), {{"cube", straddling}}, kNear, kFar, &report);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(report.region, cv::Rect(0, 0, k.width, k.height));
  EXPECT_GT(cv::norm(*out, frame, cv::NORM_L1), 0.0);
}

TEST(InserterTest, BadInputIsRefusedWithTheFieldNamed) {
  const CameraIntrinsics k = TestCamera();
  auto inserter = MakeInserter();
  ASSERT_NE(inserter, nullptr);
  ASSERT_TRUE(inserter->AddModel("cube", MakeCube(0.5)).ok());
  const cv::Mat frame = Background(k);
  const Eigen::Matrix4d pose = SomeCamFromModel(1.0);
  auto field = [&](const cv::Mat& bgr, const cv::Mat& depth, const std::vector<ModelDraw>& draws, double near = kNear,
                   double far = kFar) {
    return ErrorField(inserter->Composite(bgr, depth, draws, near, far).status());
  };
  EXPECT_EQ(field(cv::Mat(100, 100, CV_8UC3), cv::Mat(), {{"cube", pose}}), "bgr");
  EXPECT_EQ(field(cv::Mat(k.height, k.width, CV_8UC1), cv::Mat(), {{"cube", pose}}), "bgr");
  EXPECT_EQ(field(cv::Mat(), cv::Mat(), {{"cube", pose}}), "bgr");
  EXPECT_EQ(field(frame, cv::Mat(k.height, k.width, CV_16UC1), {{"cube", pose}}), "real_depth");
  EXPECT_EQ(field(frame, cv::Mat(k.height * 2, k.width * 2, CV_32FC1), {{"cube", pose}}), "real_depth");
  EXPECT_EQ(field(frame, cv::Mat(), {{"cube", pose}}, 0.0), "near");
  EXPECT_EQ(field(frame, cv::Mat(), {{"cube", pose}}, 1.0, 0.5), "far");
  const auto unknown = inserter->Composite(frame, cv::Mat(), {{"cube", pose}, {"teapot", pose}}, kNear, kFar);
  EXPECT_EQ(unknown.status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ErrorField(unknown.status()), "draws[1].model_id");
  EXPECT_THAT(std::string(unknown.status().message()), ::testing::HasSubstr("'teapot'"));
  Eigen::Matrix4d nan_pose = pose;
  nan_pose(1, 2) = std::nan("");
  EXPECT_EQ(field(frame, cv::Mat(), {{"cube", nan_pose}}), "draws[0].cam_from_model");
  Eigen::Matrix4d projective = pose;
  projective(3, 2) = 1.0;
  EXPECT_EQ(field(frame, cv::Mat(), {{"cube", projective}}), "draws[0].cam_from_model");
  Eigen::Matrix4d flat = pose;
  flat.topLeftCorner<3, 3>().col(2).setZero();
  EXPECT_EQ(field(frame, cv::Mat(), {{"cube", flat}}), "draws[0].cam_from_model");

  Mesh broken = MakeCube(1.0);
  broken.indices.back() = 999;
  EXPECT_EQ(ErrorField(inserter->AddModel("broken", broken)), "mesh.indices");
  EXPECT_FALSE(inserter->HasModel("broken"));
  EXPECT_EQ(ErrorField(inserter->AddModel("", MakeCube(1.0))), "model_id");
  EXPECT_EQ(inserter->RemoveModel("nope").code(), absl::StatusCode::kNotFound);
  EXPECT_TRUE(inserter->RemoveModel("cube").ok());
  EXPECT_FALSE(inserter->HasModel("cube"));

  InserterOptions options;
  options.occlusion_tolerance = -1.0;
  EXPECT_EQ(ErrorField(Inserter::Create(k, options).status()), "occlusion_tolerance");
  options = InserterOptions();
  options.jpeg_quality = 0;
  EXPECT_EQ(ErrorField(Inserter::Create(k, options).status()), "jpeg_quality");
  options = InserterOptions();
  options.max_vertices_per_model = 100;
  auto small = Inserter::Create(k, options);
  ASSERT_TRUE(small.ok());
  EXPECT_THAT(std::string((*small)->AddModel("grid", MakeGrid(1.0, 20)).message()),
              ::testing::HasSubstr("above limits.max_vertices 100"));
}

}  // namespace
}  // namespace marrt
