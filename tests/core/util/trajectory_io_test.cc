// Pins the trajectory readers and writers: TUM round trip, comments and blank lines, errors that
// name the line, and the KITTI convention (world_from_cam; the car drives along +z of the first
// camera) on an excerpt of real KITTI poses.
#include "server/core/util/trajectory_io.h"

#include <cmath>
#include <fstream>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace marrt {
namespace {

using ::testing::HasSubstr;

// A file under the test's temporary directory, named after the running test.
std::string TempPath(const std::string& suffix) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  return ::testing::TempDir() + "/" + info->test_suite_name() + "_" + info->name() + suffix;
}

std::string WriteText(const std::string& suffix, const std::string& text) {
  const std::string path = TempPath(suffix);
  std::ofstream(path) << text;
  return path;
}

// First five lines of KITTI odometry poses (../shared/data/kitti_seq1/poses.txt; KITTI,
// CC BY-NC-SA 3.0): row-major 3x4 world_from_cam, the car moving ~1.19 m a frame.
constexpr const char* kKittiExcerpt =
    "1.000000e+00 1.197625e-11 1.704638e-10 0.000000e+00 1.197625e-11 1.000000e+00 3.562503e-10 -1.110223e-16 "
    "1.704638e-10 3.562503e-10 1.000000e+00 2.220446e-16\n"
    "9.999995e-01 7.196824e-04 -6.870876e-04 -1.401751e-02 -7.197717e-04 9.999997e-01 -1.295633e-04 -2.820321e-02 "
    "6.869946e-04 1.300585e-04 9.999998e-01 1.198998e+00\n"
    "9.999981e-01 1.430880e-03 -1.366265e-03 -2.787365e-02 -1.431233e-03 9.999989e-01 -2.576187e-04 -5.608120e-02 "
    "1.365895e-03 2.595743e-04 9.999990e-01 2.384181e+00\n"
    "9.999956e-01 2.145639e-03 -2.049036e-03 -4.180320e-02 -2.146435e-03 9.999976e-01 -3.863468e-04 -8.410629e-02 "
    "2.048203e-03 3.907438e-04 9.999978e-01 3.575628e+00\n"
    "9.999922e-01 2.860329e-03 -2.731935e-03 -5.573543e-02 -2.861747e-03 9.999957e-01 -5.150906e-04 -1.121362e-01 "
    "2.730451e-03 5.229053e-04 9.999961e-01 4.767291e+00\n";

Trajectory SomeTrajectory() {
  Trajectory t;
  for (int i = 0; i < 25; ++i) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(0.13 * i, Eigen::Vector3d(1.0, 0.5 * i, -2.0).normalized()));
    t.push_back({1305031102.175304 + 0.0333 * i, Rigid3d(q, Eigen::Vector3d(0.5 * i, -1.25 + 0.01 * i * i, 3.0))});
  }
  return t;
}

TEST(TumTrajectory, WriteThenReadGivesTheSamePoses) {
  const Trajectory written = SomeTrajectory();
  const std::string path = TempPath(".tum");
  ASSERT_TRUE(WriteTumTrajectory(path, written).ok());
  absl::StatusOr<Trajectory> read = ReadTumTrajectory(path);
  ASSERT_TRUE(read.ok()) << read.status();
  ASSERT_EQ(read->size(), written.size());
  for (size_t i = 0; i < written.size(); ++i) {
    EXPECT_NEAR((*read)[i].timestamp_s, written[i].timestamp_s, 1e-6) << i;
    EXPECT_LT(((*read)[i].world_from_cam.translation - written[i].world_from_cam.translation).norm(), 1e-8) << i;
    EXPECT_LT(RotationAngleDeg((*read)[i].world_from_cam.rotation, written[i].world_from_cam.rotation), 1e-6) << i;
  }
}

TEST(TumTrajectory, SkipsCommentsBlankLinesAndCarriageReturns) {
  const std::string path = WriteText(".tum",
                                     "# timestamp tx ty tz qx qy qz qw\n"
                                     "\n"
                                     "   \t \n"
                                     "  # an indented comment\n"
                                     "1.0 1 2 3 0 0 0 1\r\n"
                                     "\n"
                                     "2.5 4 5 6 0 0 0.7071067811865476 0.7071067811865476\n");
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(path);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 2u);
  EXPECT_EQ((*t)[0].timestamp_s, 1.0);
  EXPECT_EQ((*t)[0].world_from_cam.translation, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ((*t)[1].timestamp_s, 2.5);
  // qw is the last column: a 90 degree turn about z maps x to y.
  EXPECT_LT(((*t)[1].world_from_cam.rotation * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
}

TEST(TumTrajectory, AMalformedLineGivesAnErrorNamingItsNumber) {
  const std::string path = WriteText(".tum",
                                     "# header\n"
                                     "1.0 1 2 3 0 0 0 1\n"
                                     "\n"
                                     "2.0 1 2 3 0 0 1\n");  // line 4: seven numbers
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(path);
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(t.status().message(), HasSubstr(path + ":4:"));
}

TEST(TumTrajectory, TextInsteadOfANumberGivesAnErrorNamingTheLine) {
  const std::string path = WriteText(".tum", "1.0 1 2 3 0 0 0 1\n2.0 1 two 3 0 0 0 1\n");
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(path);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr(":2:"));
}

TEST(TumTrajectory, ExtraColumnsAreAnErrorNotSilentlyDropped) {
  // A KITTI line read as TUM would otherwise become a wrong pose without a word.
  const std::string path = WriteText(".tum", "1 0 0 0 1 0 0 0 1 0 0 0\n");
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(path);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr(":1:"));
}

TEST(TumTrajectory, AZeroQuaternionIsAnError) {
  const std::string path = WriteText(".tum", "1.0 1 2 3 0 0 0 0\n");
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(path);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr("quaternion"));
}

TEST(TumTrajectory, AMissingFileIsNotFoundNamingThePath) {
  absl::StatusOr<Trajectory> t = ReadTumTrajectory("/nonexistent/dir/traj.tum");
  ASSERT_FALSE(t.ok());
  EXPECT_EQ(t.status().code(), absl::StatusCode::kNotFound);
  EXPECT_THAT(t.status().message(), HasSubstr("/nonexistent/dir/traj.tum"));
}

TEST(TumTrajectory, AnEmptyFileIsAnEmptyTrajectory) {
  absl::StatusOr<Trajectory> t = ReadTumTrajectory(WriteText(".tum", ""));
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_TRUE(t->empty());
}

TEST(KittiTrajectory, ReadsRealPosesAsWorldFromCam) {
  const std::string path = WriteText(".txt", kKittiExcerpt);
  absl::StatusOr<Trajectory> t = ReadKittiTrajectory(path, 10.0);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 5u);
  // The first pose is the identity: the world frame is the first camera.
  EXPECT_LT((*t)[0].world_from_cam.translation.norm(), 1e-9);
  EXPECT_LT(RotationAngleDeg((*t)[0].world_from_cam.rotation, Eigen::Quaterniond::Identity()), 1e-6);
  for (size_t i = 0; i < t->size(); ++i) EXPECT_DOUBLE_EQ((*t)[i].timestamp_s, i / 10.0);
  // Row-major 3x4: the translation is the last column.
  EXPECT_NEAR((*t)[1].world_from_cam.translation.x(), -1.401751e-02, 1e-12);
  EXPECT_NEAR((*t)[1].world_from_cam.translation.z(), 1.198998, 1e-12);
  EXPECT_NEAR((*t)[1].world_from_cam.RotationMatrix()(0, 1), 7.196824e-04, 1e-6);
  // world_from_cam, not cam_from_world: the camera centre moves forward along +z of the first
  // camera, ~1.19 m a frame, and the camera looks where it goes.
  const Eigen::Vector3d motion = (*t)[4].world_from_cam.translation - (*t)[0].world_from_cam.translation;
  EXPECT_NEAR(motion.z(), 4 * 1.19, 0.1);
  EXPECT_LT(std::hypot(motion.x(), motion.y()), 0.05 * motion.z());
  EXPECT_GT((*t)[4].world_from_cam.RotationMatrix().col(2).dot(motion.normalized()), 0.999);
}

TEST(KittiTrajectory, TheWholeSequenceDrivesSixtyMetresForward) {
  const std::string path = std::string(MARRT_SOURCE_DIR) + "/../shared/data/kitti_seq1/poses.txt";
  if (!std::ifstream(path)) GTEST_SKIP() << "KITTI sample not present at " << path << "; skipping";
  absl::StatusOr<Trajectory> t = ReadKittiTrajectory(path, 10.0);
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->size(), 51u);
  EXPECT_LT(t->front().world_from_cam.translation.norm(), 1e-9);
  const Eigen::Vector3d last = t->back().world_from_cam.translation;
  EXPECT_GT(last.z(), 55.0);
  EXPECT_LT(last.z(), 65.0);
  EXPECT_LT(std::hypot(last.x(), last.y()), 3.0);
  EXPECT_DOUBLE_EQ(t->back().timestamp_s, 5.0);
}

TEST(KittiTrajectory, AShortLineGivesAnErrorNamingItsNumber) {
  const std::string path = WriteText(".txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  absl::StatusOr<Trajectory> t = ReadKittiTrajectory(path, 10.0);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr(path + ":2:"));
}

TEST(KittiTrajectory, AMatrixThatIsNotARotationIsAnError) {
  // A projection matrix (KITTI calib.txt P0) passed as poses.
  const std::string path = WriteText(".txt", "7.070912e+02 0 6.018873e+02 0 0 7.070912e+02 1.831104e+02 0 0 0 1 0\n");
  absl::StatusOr<Trajectory> t = ReadKittiTrajectory(path, 10.0);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr(":1:"));
  EXPECT_THAT(t.status().message(), HasSubstr("rotation"));
}

TEST(KittiTrajectory, ANonPositiveFrameRateIsAnError) {
  absl::StatusOr<Trajectory> t = ReadKittiTrajectory(WriteText(".txt", kKittiExcerpt), 0.0);
  ASSERT_FALSE(t.ok());
  EXPECT_THAT(t.status().message(), HasSubstr("fps"));
}

}  // namespace
}  // namespace marrt
