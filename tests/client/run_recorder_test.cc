// The client's recording of a run across a reconnect: each new stream numbers its frames from 0
// again (frame_index), so the saved images are named by the client's sequence and none is lost.
#include "client/run_recorder.h"

#include <stdlib.h>

#include <filesystem>
#include <set>
#include <string>

#include <gtest/gtest.h>

namespace marrt::client {
namespace {

namespace fs = std::filesystem;

std::string MakeTempDir() {
  std::string pattern = (fs::temp_directory_path() / "marrt_recorder_XXXXXX").string();
  return mkdtemp(pattern.data());
}

v1::TrackResponse Started(const std::string& session_id) {
  v1::TrackResponse r;
  r.mutable_started()->set_session_id(session_id);
  return r;
}

// A posed frame with a depth map, as the server sends it.
v1::TrackResponse Frame(uint64_t frame_index, uint64_t client_sequence) {
  v1::TrackResponse r;
  r.set_frame_index(frame_index);
  r.set_client_sequence(client_sequence);
  r.set_timestamp_s(client_sequence / 30.0);
  r.set_state(v1::TRACKING_STATE_TRACKING);
  r.set_has_pose(true);
  r.mutable_world_from_cam()->mutable_rotation()->set_w(1.0);
  r.mutable_depth()->set_encoding(v1::DEPTH_ENCODING_PNG16_MM);
  r.mutable_depth()->set_data("frame " + std::to_string(client_sequence));
  return r;
}

TEST(RunRecorder, ImagesAfterAReconnectDoNotOverwriteTheFirstSessions) {
  const std::string dir = MakeTempDir();
  absl::StatusOr<std::unique_ptr<RunRecorder>> recorder = RunRecorder::Create(dir);
  ASSERT_TRUE(recorder.ok()) << recorder.status();
  ASSERT_TRUE((*recorder)->Record(Started("s1")).ok());
  for (uint64_t i = 0; i < 3; ++i) ASSERT_TRUE((*recorder)->Record(Frame(i, i)).ok());
  // The stream is cut; the client reconnects and goes on with the source's frame 3.
  ASSERT_TRUE((*recorder)->Record(Started("s2")).ok());
  for (uint64_t i = 0; i < 3; ++i) ASSERT_TRUE((*recorder)->Record(Frame(i, 3 + i)).ok());
  v1::TrackResponse revised = Frame(2, 5);
  v1::RevisedPose* pose = revised.add_revised_poses();
  pose->set_frame_index(0);
  pose->set_client_sequence(3);
  pose->mutable_world_from_cam()->mutable_rotation()->set_w(1.0);
  ASSERT_TRUE((*recorder)->Record(revised).ok());

  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir + "/depth")) names.insert(entry.path().filename().string());
  EXPECT_EQ(names, (std::set<std::string>{"000000.png", "000001.png", "000002.png", "000003.png", "000004.png",
                                          "000005.png"}));
  EXPECT_EQ((*recorder)->depth_maps(), 7);
  EXPECT_EQ((*recorder)->revised(), 1);
  EXPECT_EQ((*recorder)->session_ids(), (std::vector<std::string>{"s1", "s2"}));
  ASSERT_TRUE((*recorder)->Finish(1.0, 6).ok());
  EXPECT_TRUE(fs::exists(dir + "/poses.tum"));
  EXPECT_TRUE(fs::exists(dir + "/poses.session2.tum"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace marrt::client
