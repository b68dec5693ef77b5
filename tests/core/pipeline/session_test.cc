// The core Session (pipeline/session.h) on frames that need no rendering: a joining camera waits
// for the session's map and keeps waiting across a reset (it says so, and the creator is asked
// for a snapshot until it leaves), an anchor pixel outside the image is refused naming "u",
// and a camera alone starts its own map.
#include "server/core/pipeline/session.h"

#include <memory>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "tests/core/understand/synthetic_geometry.h"

namespace marrt {
namespace {

// The synthetic problems' camera at half size: 320x240, focal 250 px, centred.
CameraIntrinsics Camera() { return marrt::testing::TestCamera().Resized(320, 240); }

SessionFrame NoiseFrame(uint64_t seed) {
  SessionFrame frame;
  frame.gray = cv::Mat(240, 320, CV_8UC1);
  cv::RNG rng(seed);
  rng.fill(frame.gray, cv::RNG::UNIFORM, 0, 256);
  frame.timestamp_s = seed / 30.0;
  return frame;
}

TEST(Session, AJoinerWaitsForTheSharedMapAcrossAReset) {
  auto shared = std::make_shared<SharedMap>();
  {
    absl::StatusOr<std::unique_ptr<Session>> joiner = Session::Create(Camera(), SessionSetup(), shared, /*joins=*/true);
    ASSERT_TRUE(joiner.ok()) << joiner.status();
    EXPECT_TRUE(shared->Wanted());
    SessionReport report = (*joiner)->Process(NoiseFrame(1));
    EXPECT_EQ(report.tracking.state, TrackingState::kInitializing);
    EXPECT_NE(report.tracking.note.find("joining the session's map"), std::string::npos) << report.tracking.note;
    EXPECT_FALSE(report.tracking.has_pose);
    ASSERT_TRUE(report.registered.has_value());

    (*joiner)->Reset();
    EXPECT_TRUE(shared->Wanted());
    report = (*joiner)->Process(NoiseFrame(2));
    EXPECT_NE(report.tracking.note.find("joining the session's map"), std::string::npos) << report.tracking.note;
  }
  EXPECT_FALSE(shared->Wanted()) << "a joiner that leaves stops asking for snapshots";
}

TEST(Session, ACameraAloneTakesItsOwnReference) {
  absl::StatusOr<std::unique_ptr<Session>> session = Session::Create(Camera(), SessionSetup());
  ASSERT_TRUE(session.ok()) << session.status();
  EXPECT_FALSE((*session)->wants_colour());
  const SessionReport report = (*session)->Process(NoiseFrame(3));
  EXPECT_EQ(report.tracking.note.find("joining"), std::string::npos) << report.tracking.note;
  EXPECT_EQ(report.tracking.sequence, 0u);
}

TEST(Session, AnAnchorOutsideTheImageNamesTheField) {
  absl::StatusOr<std::unique_ptr<Session>> session = Session::Create(Camera(), SessionSetup());
  ASSERT_TRUE(session.ok()) << session.status();
  const absl::StatusOr<AnchorHit> hit = (*session)->PlaceAnchor("a", 320.0, 10.0);
  ASSERT_FALSE(hit.ok());
  EXPECT_EQ(hit.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(hit.status().message()).find("u"), std::string::npos) << hit.status();
  EXPECT_NE(std::string(hit.status().message()).find("320x240"), std::string::npos) << hit.status();
  // Inside the image but before any pose: the Register refuses it.
  EXPECT_FALSE((*session)->PlaceAnchor("a", 10.0, 10.0).ok());
}

TEST(Session, BadOptionsAreRefused) {
  SessionSetup setup;
  setup.outputs.depth_every = 0;
  const absl::StatusOr<std::unique_ptr<Session>> session = Session::Create(Camera(), setup);
  ASSERT_FALSE(session.ok());
  EXPECT_NE(std::string(session.status().message()).find("outputs.depth.every_n_frames"), std::string::npos)
      << session.status();
}

}  // namespace
}  // namespace marrt
