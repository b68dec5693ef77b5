// Records a run's responses for the user: `poses.tum` (world_from_cam of every frame with a
// pose: the newest one, so a revised pose sent once the map initialised replaces the live one or
// poses a frame that had none; written at the end of the run), `frames.jsonl` (every frame response, all fields except
// images), `groundtruth.tum` when the source has ground truth, and `summary.json`; the Register's images as they
// arrive: `depth/NNNNNN.png` (16-bit, as sent) or `depth/NNNNNN.f32` (raw float32) and `composite/NNNNNN.jpg`, NNNNNN
// the frame's client_sequence (the source's frame number: unique across reconnects); plus the running counts behind the
// progress line and the end-of-run summary (states, frames per second, per-stage timing medians); with outputs.map,
// `map.ply` and `map_keyframes.tum` at the end (map_copy.h). After a reconnect (a new session: its own world frame and
// map), the later sessions' poses go to `poses.session2.tum`, `poses.session3.tum`, ... and the map copy starts over.
#pragma once

#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "client/map_copy.h"
#include "marrt/v1/marrt.pb.h"
#include "server/core/util/trajectory_io.h"

namespace marrt::client {

class RunRecorder {
 public:
  // `out_dir` empty: nothing is written, only counted.
  static absl::StatusOr<std::unique_ptr<RunRecorder>> Create(const std::string& out_dir);

  absl::Status Record(const v1::TrackResponse& response);
  absl::Status WriteGroundTruth(const Trajectory& ground_truth);
  // End-to-end latencies (frame written -> answer read), milliseconds, for the summary.
  void RecordLatencies(std::vector<double> latency_ms) { latency_ms_ = std::move(latency_ms); }
  // Writes summary.json and closes the files.
  absl::Status Finish(double wall_s, int frames_sent);

  int frame_responses() const { return frame_responses_; }
  int depth_maps() const { return depth_maps_; }
  int composites() const { return composites_; }
  int with_pose() const { return with_pose_; }  // live
  int revised() const { return static_cast<int>(revised_frames_.size()); }
  const std::map<std::string, int>& state_counts() const { return state_counts_; }
  const v1::TrackResponse& last() const { return last_; }
  const MapCopy& map() const { return map_; }
  int map_updates() const { return map_updates_; }
  // The sessions the run went through, in order (more than one after a reconnect).
  const std::vector<std::string>& session_ids() const { return session_ids_; }

  // Human-readable summary: states, fps, and a per-stage timing table (median, p90, max in ms).
  std::string SummaryText(double wall_s, int frames_sent) const;

 private:
  explicit RunRecorder(std::string out_dir) : out_dir_(std::move(out_dir)) {}

  std::string out_dir_;
  std::ofstream frames_;
  std::map<uint64_t, StampedPose> poses_;  // by frame index: the newest pose of each frame (this session)
  std::vector<std::map<uint64_t, StampedPose>> earlier_poses_;  // the sessions before this one
  std::vector<std::string> session_ids_;
  std::map<uint64_t, bool> revised_frames_;  // by client_sequence
  int frame_responses_ = 0;
  int with_pose_ = 0;
  int depth_maps_ = 0;
  int composites_ = 0;
  std::optional<double> first_pose_time_;
  std::map<std::string, int> state_counts_;
  std::vector<std::string> stage_order_;
  std::map<std::string, std::vector<double>> stage_ms_;
  std::vector<double> total_ms_;
  std::vector<double> latency_ms_;
  v1::TrackResponse last_;
  MapCopy map_;
  int map_updates_ = 0;
};

}  // namespace marrt::client
