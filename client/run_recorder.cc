#include "client/run_recorder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace marrt::client {
namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::lround(q * static_cast<double>(v.size() - 1))));
  return v[i];
}

std::string StateName(v1::TrackingState s) {
  std::string name = v1::TrackingState_Name(s);
  const std::string prefix = "TRACKING_STATE_";
  return name.rfind(prefix, 0) == 0 ? name.substr(prefix.size()) : name;
}

Rigid3d FromProto(const v1::Transform& transform) {
  const auto& q = transform.rotation();
  const auto& t = transform.translation();
  return Rigid3d(Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z()), Eigen::Vector3d(t.x(), t.y(), t.z()));
}

}  // namespace

absl::StatusOr<std::unique_ptr<RunRecorder>> RunRecorder::Create(const std::string& out_dir) {
  std::unique_ptr<RunRecorder> r(new RunRecorder(out_dir));
  if (out_dir.empty()) return r;
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return absl::UnavailableError(absl::StrCat("--out ", out_dir, ": ", ec.message()));
  r->frames_.open(out_dir + "/frames.jsonl");
  if (!r->frames_) return absl::UnavailableError(absl::StrCat("--out ", out_dir, ": cannot write files"));
  return r;
}

absl::Status RunRecorder::Record(const v1::TrackResponse& response) {
  if (response.has_started()) {
    if (!session_ids_.empty()) {  // a reconnect: a new world frame and map
      earlier_poses_.push_back(std::move(poses_));
      poses_.clear();
      map_ = MapCopy();
    }
    session_ids_.push_back(response.started().session_id());
  }
  if (response.has_map()) {  // on any response: the server may move a delta onto the next one it sends
    map_.Apply(response.map());
    ++map_updates_;
  }
  const bool is_frame = response.state() != v1::TRACKING_STATE_UNSPECIFIED;
  if (!is_frame) return absl::OkStatus();
  ++frame_responses_;
  ++state_counts_[StateName(response.state())];
  last_ = response;
  double total = 0.0;
  for (const v1::StageTiming& t : response.timings()) {
    if (!stage_ms_.count(t.stage())) stage_order_.push_back(t.stage());
    stage_ms_[t.stage()].push_back(t.micros() / 1000.0);
    total += t.micros() / 1000.0;
  }
  if (response.timings_size() > 0) total_ms_.push_back(total);
  if (response.has_pose()) {
    ++with_pose_;
    if (!first_pose_time_) first_pose_time_ = response.timestamp_s();
    poses_[response.frame_index()] = {response.timestamp_s(), FromProto(response.world_from_cam())};
  }
  for (const v1::RevisedPose& revised : response.revised_poses()) {
    poses_[revised.frame_index()] = {revised.timestamp_s(), FromProto(revised.world_from_cam())};
    revised_frames_[revised.client_sequence()] = true;
  }
  if (response.has_depth()) ++depth_maps_;
  if (response.has_composite()) ++composites_;
  if (!out_dir_.empty() && (response.has_depth() || response.has_composite())) {
    auto save = [&](const std::string& folder, const std::string& ext, const std::string& data) -> absl::Status {
      std::error_code ec;
      std::filesystem::create_directories(out_dir_ + "/" + folder, ec);
      // Named by the client's sequence (the source's frame number), which runs on across a
      // reconnect, where each new stream's frame_index starts again at 0.
      const std::string path = absl::StrFormat("%s/%s/%06d.%s", out_dir_, folder, response.client_sequence(), ext);
      std::ofstream file(path, std::ios::binary);
      file.write(data.data(), static_cast<std::streamsize>(data.size()));
      if (!file) return absl::UnavailableError(absl::StrCat("cannot write ", path));
      return absl::OkStatus();
    };
    if (response.has_depth()) {
      const bool png = response.depth().encoding() == v1::DEPTH_ENCODING_PNG16_MM;
      if (absl::Status st = save("depth", png ? "png" : "f32", response.depth().data()); !st.ok()) return st;
    }
    if (response.has_composite()) {
      if (absl::Status st = save("composite", "jpg", response.composite().data()); !st.ok()) return st;
    }
  }
  if (frames_.is_open()) {
    v1::TrackResponse copy = response;
    copy.clear_composite();
    copy.clear_map();  // the map goes to map.ply
    copy.clear_depth();
    std::string json;
    google::protobuf::util::JsonPrintOptions options;
    options.preserve_proto_field_names = true;
    options.always_print_primitive_fields = true;
    if (!google::protobuf::util::MessageToJsonString(copy, &json, options).ok()) {
      return absl::InternalError("cannot format a response as JSON");
    }
    frames_ << json << '\n';
  }
  return absl::OkStatus();
}

absl::Status RunRecorder::WriteGroundTruth(const Trajectory& ground_truth) {
  if (out_dir_.empty()) return absl::OkStatus();
  return WriteTumTrajectory(out_dir_ + "/groundtruth.tum", ground_truth);
}

std::string RunRecorder::SummaryText(double wall_s, int frames_sent) const {
  int any_pose = static_cast<int>(poses_.size());
  for (const auto& earlier : earlier_poses_) any_pose += static_cast<int>(earlier.size());
  std::string s = absl::StrFormat(
      "frames sent %d, answered %d, with a pose %d live (%.1f%%), %d with the revised poses (%.1f%%), %.1f frames/s\n",
      frames_sent, frame_responses_, with_pose_, frame_responses_ ? 100.0 * with_pose_ / frame_responses_ : 0.0,
      any_pose, frame_responses_ ? 100.0 * any_pose / frame_responses_ : 0.0,
      wall_s > 0 ? frame_responses_ / wall_s : 0.0);
  absl::StrAppend(&s, "states:");
  for (const auto& [state, n] : state_counts_) absl::StrAppend(&s, " ", state, "=", n);
  absl::StrAppend(&s, "\n");
  if (depth_maps_ > 0 || composites_ > 0) {
    absl::StrAppend(&s, absl::StrFormat("depth maps %d, composited frames %d\n", depth_maps_, composites_));
  }
  absl::StrAppend(&s, absl::StrFormat("%-12s %8s %8s %8s %7s\n", "stage", "median", "p90", "max", "frames"));
  auto row = [&](const std::string& name, const std::vector<double>& v) {
    absl::StrAppend(&s, absl::StrFormat("%-12s %6.2fms %6.2fms %6.2fms %7d\n", name, Percentile(v, 0.5),
                                        Percentile(v, 0.9), Percentile(v, 1.0), static_cast<int>(v.size())));
  };
  for (const std::string& stage : stage_order_) row(stage, stage_ms_.at(stage));
  row("total", total_ms_);
  if (!latency_ms_.empty()) {
    absl::StrAppend(&s,
                    absl::StrFormat("end-to-end latency (frame sent -> answer received): median %.1f ms, p99 %.1f ms\n",
                                    Percentile(latency_ms_, 0.5), Percentile(latency_ms_, 0.99)));
  }
  return s;
}

absl::Status RunRecorder::Finish(double wall_s, int frames_sent) {
  if (out_dir_.empty()) return absl::OkStatus();
  frames_.close();
  size_t any_pose = 0;
  for (size_t k = 0; k <= earlier_poses_.size(); ++k) {
    const std::map<uint64_t, StampedPose>& session = k < earlier_poses_.size() ? earlier_poses_[k] : poses_;
    any_pose += session.size();
    const std::string path = k == 0 ? out_dir_ + "/poses.tum" : absl::StrCat(out_dir_, "/poses.session", k + 1, ".tum");
    std::ofstream poses(path);
    poses << "# timestamp tx ty tz qx qy qz qw (world_from_cam; the newest pose of each frame)\n";
    for (const auto& [frame_index, pose] : session) poses << FormatTumLine(pose) << '\n';
    if (!poses) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  }
  if (map_updates_ > 0) {
    if (absl::Status st = map_.WritePly(out_dir_ + "/map.ply"); !st.ok()) return st;
    if (absl::Status st = map_.WriteKeyframesTum(out_dir_ + "/map_keyframes.tum"); !st.ok()) return st;
  }
  std::ofstream out(out_dir_ + "/summary.json");
  out << "{\"frames_sent\": " << frames_sent << ", \"frame_responses\": " << frame_responses_
      << ", \"with_pose\": " << with_pose_ << ", \"revised_poses\": " << revised_frames_.size()
      << ", \"with_any_pose\": " << any_pose << ", \"wall_s\": " << wall_s
      << ", \"fps\": " << (wall_s > 0 ? frame_responses_ / wall_s : 0.0);
  if (first_pose_time_) out << ", \"first_pose_timestamp_s\": " << *first_pose_time_;
  if (map_updates_ > 0) {
    out << ", \"map_updates\": " << map_updates_ << ", \"map_points\": " << map_.num_points()
        << ", \"map_keyframes\": " << map_.num_keyframes();
  }
  out << ", \"sessions\": [";
  for (size_t k = 0; k < session_ids_.size(); ++k) out << (k ? ", " : "") << '"' << session_ids_[k] << '"';
  out << "], \"states\": {";
  bool first = true;
  for (const auto& [state, n] : state_counts_) {
    out << (first ? "" : ", ") << '"' << state << "\": " << n;
    first = false;
  }
  out << "}, \"stage_median_ms\": {";
  first = true;
  for (const std::string& stage : stage_order_) {
    out << (first ? "" : ", ") << '"' << stage << "\": " << Percentile(stage_ms_.at(stage), 0.5);
    first = false;
  }
  out << "}, \"total_median_ms\": " << Percentile(total_ms_, 0.5);
  if (!latency_ms_.empty()) {
    out << ", \"latency_median_ms\": " << Percentile(latency_ms_, 0.5)
        << ", \"latency_p99_ms\": " << Percentile(latency_ms_, 0.99);
  }
  out << "}\n";
  return out ? absl::OkStatus() : absl::DataLossError("cannot write summary.json");
}

}  // namespace marrt::client
