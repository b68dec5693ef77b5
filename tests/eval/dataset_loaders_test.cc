// The data-set loaders convert each convention to world_from_cam correctly: first on small files
// this test writes (parsing, pairing, the inversion of ViSP's cMo), then on the real sets in
// ../shared/data (skipped when absent), where features matched by KLT between two frames must
// lie on the epipolar lines that the converted ground truth implies (the data's README measured
// 0.1-1.4 px with correct conventions), and the motion must point the way the footage moves.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "tools/eval/image_sequence.h"
#include "tools/eval/kitti_sequence.h"
#include "tools/eval/video_sequence.h"
#include "tools/eval/visp_sequence.h"

namespace marrt::eval {
namespace {

namespace fs = std::filesystem;

const std::string kData = std::string(MARRT_SOURCE_DIR) + "/../shared/data";

// A fresh folder for one test's files.
std::string TestDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::path(::testing::TempDir()) / (std::string(info->test_suite_name()) + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir.string();
}

void WriteFile(const std::string& path, const std::string& text) {
  fs::create_directories(fs::path(path).parent_path());
  std::ofstream(path) << text;
}

void WriteImage(const std::string& path, int width, int height) {
  fs::create_directories(fs::path(path).parent_path());
  ASSERT_TRUE(cv::imwrite(path, cv::Mat(height, width, CV_8UC1, cv::Scalar(128))));
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& t) {
  Eigen::Matrix3d s;
  s << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  return s;
}

// Median distance (px) of KLT matches a -> b from the epipolar lines of b_from_a, and how many
// matches survived a forward-backward check.
struct EpipolarCheck {
  double median_px = 1e9;
  int matches = 0;
};

EpipolarCheck MedianEpipolarDistance(const cv::Mat& a, const cv::Mat& b, const CameraIntrinsics& camera,
                                     const Rigid3d& b_from_a) {
  std::vector<cv::Point2f> pa, pb, back;
  cv::goodFeaturesToTrack(a, pa, 400, 0.001, 8);
  std::vector<unsigned char> ok, ok_back;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(a, b, pa, pb, ok, err, cv::Size(21, 21), 4);
  back = pa;
  cv::calcOpticalFlowPyrLK(b, a, pb, back, ok_back, err, cv::Size(21, 21), 4,
                           cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                           cv::OPTFLOW_USE_INITIAL_FLOW);
  const Eigen::Matrix3d k = camera.K();
  const Eigen::Matrix3d f =
      k.inverse().transpose() * Skew(b_from_a.translation) * b_from_a.RotationMatrix() * k.inverse();
  std::vector<double> d;
  for (size_t i = 0; i < pa.size(); ++i) {
    if (!ok[i] || !ok_back[i] || cv::norm(back[i] - pa[i]) > 0.5) continue;
    const Eigen::Vector3d xa(pa[i].x, pa[i].y, 1.0), xb(pb[i].x, pb[i].y, 1.0);
    const Eigen::Vector3d line_b = f * xa, line_a = f.transpose() * xb;
    const double r = xb.dot(line_b);
    d.push_back(0.5 * (std::abs(r) / line_b.head<2>().norm() + std::abs(r) / line_a.head<2>().norm()));
  }
  EpipolarCheck c;
  c.matches = static_cast<int>(d.size());
  if (d.empty()) return c;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  c.median_px = d[d.size() / 2];
  return c;
}

// ---------------------------------------------------------------------------------------------
// Parsing and conversion on files written here.

TEST(ImageSequence, TrailingNumberAndSortedListing) {
  EXPECT_EQ(TrailingNumber("/a/Image_0012.png"), 12);
  EXPECT_EQ(TrailingNumber("000000.png"), 0);
  EXPECT_EQ(TrailingNumber("Camera_7_b.txt"), 7);
  EXPECT_EQ(TrailingNumber("name.png"), -1);
  const std::string dir = TestDir();
  WriteFile(dir + "/b.png", "x");
  WriteFile(dir + "/a.png", "x");
  WriteFile(dir + "/c.txt", "x");
  auto files = ListFilesWithSuffix(dir, ".png");
  ASSERT_TRUE(files.ok()) << files.status();
  ASSERT_EQ(files->size(), 2u);
  EXPECT_EQ(fs::path((*files)[0]).filename(), "a.png");
  EXPECT_EQ(ListFilesWithSuffix(dir + "/none", ".png").status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(ListFilesWithSuffix(dir, ".jpg").status().code(), absl::StatusCode::kNotFound);
}

TEST(KittiSequence, IntrinsicsComeFromP0WithOrWithoutItsLabel) {
  const std::string dir = TestDir();
  const std::string p0 = "7.0e+02 0 6.0e+02 0 0 7.1e+02 1.8e+02 0 0 0 1 0";
  WriteFile(dir + "/plain.txt", p0 + "\n7.0e+02 0 6.0e+02 -3.8e+02 0 7.1e+02 1.8e+02 0 0 0 1 0\n");
  WriteFile(dir + "/labelled.txt", "P0: " + p0 + "\nP1: 1 2 3\n");
  for (const char* name : {"/plain.txt", "/labelled.txt"}) {
    auto k = ReadKittiIntrinsics(dir + name);
    ASSERT_TRUE(k.ok()) << k.status();
    EXPECT_DOUBLE_EQ(k->fx, 700.0);
    EXPECT_DOUBLE_EQ(k->fy, 710.0);
    EXPECT_DOUBLE_EQ(k->cx, 600.0);
    EXPECT_DOUBLE_EQ(k->cy, 180.0);
  }
  WriteFile(dir + "/p1.txt", "7.0e+02 0 6.0e+02 -3.8e+02 0 7.1e+02 1.8e+02 0 0 0 1 0\n");
  EXPECT_EQ(ReadKittiIntrinsics(dir + "/p1.txt").status().code(), absl::StatusCode::kInvalidArgument);
  WriteFile(dir + "/short.txt", "1 2 3\n");
  EXPECT_EQ(ReadKittiIntrinsics(dir + "/short.txt").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(KittiSequence, PosesAreWorldFromCamAsWritten) {
  const std::string dir = TestDir();
  WriteFile(dir + "/calib.txt", "P0: 500 0 20 0 0 500 15 0 0 0 1 0\n");
  // Frame 1: 1.2 m along the first camera's z, turned 90 degrees about y.
  WriteFile(dir + "/poses.txt",
            "1 0 0 0 0 1 0 0 0 0 1 0\n"
            "0 0 1 0.1 0 1 0 0.2 -1 0 0 1.2\n");
  WriteImage(dir + "/image_l/000000.png", 40, 30);
  WriteImage(dir + "/image_l/000001.png", 40, 30);
  auto seq = LoadKittiSequence(dir, 10.0);
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ(seq->intrinsics.width, 40);
  EXPECT_EQ(seq->intrinsics.height, 30);
  ASSERT_EQ(seq->ground_truth.size(), 2u);
  EXPECT_DOUBLE_EQ(seq->ground_truth[1].timestamp_s, 0.1);
  const Rigid3d& world_from_cam1 = seq->ground_truth[1].world_from_cam;
  EXPECT_NEAR((world_from_cam1.translation - Eigen::Vector3d(0.1, 0.2, 1.2)).norm(), 0.0, 1e-12);
  // Camera 1's optical axis (its z) is the third column of R: world +x.
  EXPECT_NEAR((world_from_cam1.rotation * Eigen::Vector3d::UnitZ() - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  auto frame = ReadGrayFrame(*seq, 1);
  ASSERT_TRUE(frame.ok()) << frame.status();
  EXPECT_EQ(frame->type(), CV_8UC1);

  WriteImage(dir + "/image_l/000002.png", 40, 30);
  EXPECT_EQ(LoadKittiSequence(dir, 10.0).status().code(), absl::StatusCode::kInvalidArgument) << "3 images, 2 poses";
}

TEST(VispSequence, CameraXmlGivesPxPyU0V0) {
  const std::string dir = TestDir();
  WriteFile(dir + "/c.xml",
            "<?xml version=\"1.0\"?>\n<conf>\n  <klt><window_size>5</window_size></klt>\n  <camera>\n"
            "    <px>700.5</px>\n    <py> 701 </py>\n    <u0>320</u0>\n    <v0>240.25</v0>\n  </camera>\n</conf>\n");
  auto k = ReadVispCameraXml(dir + "/c.xml");
  ASSERT_TRUE(k.ok()) << k.status();
  EXPECT_DOUBLE_EQ(k->fx, 700.5);
  EXPECT_DOUBLE_EQ(k->fy, 701.0);
  EXPECT_DOUBLE_EQ(k->cx, 320.0);
  EXPECT_DOUBLE_EQ(k->cy, 240.25);
  WriteFile(dir + "/bad.xml", "<conf><camera><px>700</px><py>700</py><u0>320</u0></camera></conf>");
  auto bad = ReadVispCameraXml(dir + "/bad.xml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(std::string(bad.status().message()).find("v0"), std::string::npos) << bad.status();
}

TEST(VispSequence, CMoIsInvertedToWorldFromCamAndPairedByNumber) {
  const std::string dir = TestDir();
  WriteFile(dir + "/Config/a.xml", "<conf><camera><px>100</px><py>100</py><u0>20</u0><v0>15</v0></camera></conf>");
  // cMo: the object origin 0.6 m in front of the camera, camera turned 90 degrees about z.
  const std::string cmo = "0 -1 0 0.05\n1 0 0 0.1\n0 0 1 0.6\n0 0 0 1\n";
  WriteFile(dir + "/CameraPose/Camera_001.txt", "1 0 0 0\n0 1 0 0\n0 0 1 0.5\n0 0 0 1\n");
  WriteFile(dir + "/CameraPose/Camera_002.txt", cmo);
  WriteImage(dir + "/Images/Image_0001.png", 40, 30);
  WriteImage(dir + "/Images/Image_0002.png", 40, 30);
  auto seq = LoadVispSequence(dir, 30.0);
  ASSERT_TRUE(seq.ok()) << seq.status();
  ASSERT_EQ(seq->num_frames(), 2);
  EXPECT_DOUBLE_EQ(seq->intrinsics.fx, 100.0);
  const Rigid3d cam_from_world = seq->ground_truth[1].world_from_cam.Inverse();
  EXPECT_NEAR((cam_from_world * Eigen::Vector3d::Zero() - Eigen::Vector3d(0.05, 0.1, 0.6)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((cam_from_world * Eigen::Vector3d::UnitX() - Eigen::Vector3d(0.05, 1.1, 0.6)).norm(), 0.0, 1e-12);
  // The first camera is 0.5 m from the origin, looking at it: its centre is at world z = -0.5.
  EXPECT_NEAR((seq->ground_truth[0].world_from_cam.translation - Eigen::Vector3d(0, 0, -0.5)).norm(), 0.0, 1e-12);

  WriteFile(dir + "/CameraPose/Camera_002.txt", "2 0 0 0\n0 1 0 0\n0 0 1 0.6\n0 0 0 1\n");
  EXPECT_EQ(LoadVispSequence(dir).status().code(), absl::StatusCode::kInvalidArgument) << "not a rotation";
  WriteFile(dir + "/CameraPose/Camera_002.txt", cmo);
  WriteImage(dir + "/Images/Image_0003.png", 40, 30);
  EXPECT_EQ(LoadVispSequence(dir).status().code(), absl::StatusCode::kNotFound) << "no Camera_003.txt";
}

TEST(VideoSequence, NominalCameraHasTheFieldOfViewAsked) {
  const CameraIntrinsics k = NominalIntrinsics(768, 576, 60.0);
  EXPECT_NEAR(k.fx, 384.0 / std::tan(M_PI / 6.0), 1e-9);
  EXPECT_EQ(k.fx, k.fy);
  EXPECT_DOUBLE_EQ(k.cx, 383.5);
  EXPECT_DOUBLE_EQ(k.cy, 287.5);
  EXPECT_TRUE(k.Check().ok());
}

// ---------------------------------------------------------------------------------------------
// The real sets.

TEST(KittiSequence, RealPosesAgreeWithTheImages) {
  const std::string dir = kData + "/kitti_seq1";
  if (!fs::exists(dir)) GTEST_SKIP() << "KITTI sample absent at " << dir << " (see ../shared/data/README.md)";
  auto seq = LoadKittiSequence(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ(seq->num_frames(), 51);
  EXPECT_EQ(seq->intrinsics.width, 1226);
  EXPECT_EQ(seq->intrinsics.height, 370);
  EXPECT_NEAR(seq->intrinsics.fx, 707.0912, 1e-4);
  EXPECT_NEAR(seq->intrinsics.cx, 601.8873, 1e-4);
  EXPECT_NEAR(seq->intrinsics.cy, 183.1104, 1e-4);
  // The first pose is the identity, and the car drives forward: frame 1's centre is ~1.2 m along
  // frame 0's optical axis.
  const Rigid3d& first = seq->ground_truth[0].world_from_cam;
  EXPECT_LT(first.translation.norm(), 1e-9);
  EXPECT_LT(RotationAngleDeg(first.rotation, Eigen::Quaterniond::Identity()), 1e-6);
  const Eigen::Vector3d centre1_in_cam0 = (first.Inverse() * seq->ground_truth[1].world_from_cam).translation;
  EXPECT_GT(centre1_in_cam0.z(), 1.0);
  EXPECT_LT(std::abs(centre1_in_cam0.x()) + std::abs(centre1_in_cam0.y()), 0.2);
  for (int i : {0, 20, 40}) {
    auto a = ReadGrayFrame(*seq, i), b = ReadGrayFrame(*seq, i + 1);
    ASSERT_TRUE(a.ok() && b.ok());
    const Rigid3d b_from_a = seq->ground_truth[i + 1].world_from_cam.Inverse() * seq->ground_truth[i].world_from_cam;
    const EpipolarCheck c = MedianEpipolarDistance(*a, *b, seq->intrinsics, b_from_a);
    std::printf("KITTI frames %d-%d: %d matches, median epipolar distance %.3f px\n", i, i + 1, c.matches, c.median_px);
    EXPECT_GE(c.matches, 50);
    EXPECT_LT(c.median_px, 2.0) << "frames " << i << "-" << i + 1;
  }
}

TEST(VispSequence, RealCastlePosesAgreeWithTheImages) {
  const std::string dir = kData + "/visp/Castle-simu";
  if (!fs::exists(dir)) GTEST_SKIP() << "ViSP Castle-simu absent at " << dir << " (see ../shared/data/README.md)";
  auto seq = LoadVispSequence(dir);
  ASSERT_TRUE(seq.ok()) << seq.status();
  EXPECT_EQ(seq->num_frames(), 40);
  EXPECT_EQ(seq->intrinsics.width, 640);
  EXPECT_EQ(seq->intrinsics.height, 480);
  EXPECT_DOUBLE_EQ(seq->intrinsics.fx, 700.0);
  EXPECT_DOUBLE_EQ(seq->intrinsics.fy, 700.0);
  EXPECT_DOUBLE_EQ(seq->intrinsics.cx, 320.0);
  EXPECT_DOUBLE_EQ(seq->intrinsics.cy, 240.0);
  // The object's origin is in front of the first camera and inside its image.
  const Eigen::Vector3d origin_cam0 = seq->ground_truth[0].world_from_cam.Inverse() * Eigen::Vector3d::Zero();
  ASSERT_GT(origin_cam0.z(), 0.1);
  const Eigen::Vector2d px = seq->intrinsics.NormalizedToPixel(origin_cam0.hnormalized());
  EXPECT_TRUE(px.x() > 0 && px.x() < 640 && px.y() > 0 && px.y() < 480) << px.transpose();
  for (int i : {0, 15, 30}) {
    const int j = i + 5;  // ~6 cm of baseline: epipolar lines that discriminate
    auto a = ReadGrayFrame(*seq, i), b = ReadGrayFrame(*seq, j);
    ASSERT_TRUE(a.ok() && b.ok());
    const Rigid3d b_from_a = seq->ground_truth[j].world_from_cam.Inverse() * seq->ground_truth[i].world_from_cam;
    const EpipolarCheck c = MedianEpipolarDistance(*a, *b, seq->intrinsics, b_from_a);
    // The files read the other way round (cMo taken for world_from_cam) must fail the check.
    const Rigid3d wrong = seq->ground_truth[j].world_from_cam * seq->ground_truth[i].world_from_cam.Inverse();
    const EpipolarCheck w = MedianEpipolarDistance(*a, *b, seq->intrinsics, wrong);
    std::printf("Castle frames %d-%d: %d matches, median epipolar distance %.3f px (cMo misread: %.3f px)\n", i, j,
                c.matches, c.median_px, w.median_px);
    EXPECT_GE(c.matches, 30) << "the castle is weakly textured, but not that weakly";
    EXPECT_LT(c.median_px, 2.0) << "frames " << i << "-" << j;
    EXPECT_GT(w.median_px, 3.0 * c.median_px) << "the check does not tell the conventions apart";
  }
}

TEST(VideoSequence, RealVtestOpensAndDecodesToGrey) {
  const std::string path = kData + "/video/vtest.avi";
  if (!fs::exists(path)) GTEST_SKIP() << "vtest.avi absent at " << path << " (see ../shared/data/README.md)";
  auto video = VideoSequence::Open(path);
  ASSERT_TRUE(video.ok()) << video.status();
  EXPECT_EQ((*video)->intrinsics().width, 768);
  EXPECT_EQ((*video)->intrinsics().height, 576);
  EXPECT_EQ((*video)->num_frames(), 795);
  auto frame = (*video)->Next();
  ASSERT_TRUE(frame.ok()) << frame.status();
  EXPECT_EQ(frame->type(), CV_8UC1);
  EXPECT_EQ(frame->cols, 768);
}

}  // namespace
}  // namespace marrt::eval
