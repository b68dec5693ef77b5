// One camera's AR session in the core (thesis chapter 4, Camera Setup → Register, per frame):
// the TrackingPipeline and the ArRegister paired, and the camera's side of a shared map
// (map/shared_map.h). The service hands it a decoded frame and gets one report back; it knows
// nothing of the wire (server/service/session_worker.h turns the report into a response).
//   Process      pipeline, then the Register on the frame's pose (not for dropped frames);
//                a joining camera takes the newest snapshot before the frame, and a camera with
//                a map of its own publishes one after keyframes while another waits to join
//   SetScale     SCal on the last posed frame; the Register follows a rescale
//   PlaceAnchor  a hit test on the last posed frame, at a pixel checked against the image
//   outputs.map  the map's changes since the last update (map/map_delta.h), every n-th frame
// Not thread-safe: one session's worker thread.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/map/map_delta.h"
#include "server/core/map/shared_map.h"
#include "server/core/pipeline/ar_register.h"
#include "server/core/pipeline/pipeline_options.h"
#include "server/core/pipeline/tracking_pipeline.h"

namespace marrt {

// What a session is built from (besides its camera).
struct SessionSetup {
  PipelineOptions pipeline;
  RegisterOptions register_options;
  RegisterOutputs outputs;
  std::vector<std::pair<std::string, Rigid3d>> anchors;  // world_from_anchor by id
  std::vector<RegisterModel> models;
  std::optional<MapDeltaOptions> map_output;  // outputs.map: the map's changes at a rate; unset: none
};

// One decoded frame of the session's size.
struct SessionFrame {
  cv::Mat gray;  // 8-bit, what the tracker sees
  cv::Mat bgr;   // 8-bit colour; needed only when composites are asked for (may be empty otherwise)
  double timestamp_s = 0.0;
  bool interlaced = false;
};

struct SessionReport {
  FrameReport tracking;
  std::optional<RegisterReport> registered;  // absent for frames the Pre-processor dropped
  std::optional<MapDelta> map;               // outputs.map, on the frames an update is due
};

class Session {
 public:
  // Errors: the pipeline's options; the Register's (FailedPrecondition when composites are asked
  // for and no OpenGL ES context can be had, InvalidArgument naming "models[1]..." or
  // "anchors[0]..."). `shared_map`: the session's, or null for a camera alone; `joins`: this
  // camera relocalises into it instead of starting a map of its own.
  static absl::StatusOr<std::unique_ptr<Session>> Create(const CameraIntrinsics& camera, const SessionSetup& setup,
                                                         std::shared_ptr<SharedMap> shared_map = nullptr,
                                                         bool joins = false);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  SessionReport Process(const SessionFrame& frame);

  // A new world frame: the map, the archived maps and the depth go; anchors stay. A camera
  // still waiting to join keeps waiting, for the newest snapshot.
  void Reset();

  // SCal (TrackingPipeline::SetScaleReference); an applied scale rescales the Register too.
  TrackingPipeline::ScaleOutcome SetScale(const ScaleReference& reference);

  // Places (or moves) an anchor where the ray through pixel (u, v) of the last posed frame meets
  // the scene. InvalidArgument naming "u" for a pixel outside the image.
  absl::StatusOr<AnchorHit> PlaceAnchor(const std::string& anchor_id, double u, double v);

  const CameraIntrinsics& camera() const { return camera_; }
  // Whether Process needs SessionFrame::bgr (composites or the map's colours are asked for).
  bool wants_colour() const { return wants_colour_; }

 private:
  Session(const CameraIntrinsics& camera, std::unique_ptr<TrackingPipeline> pipeline,
          std::unique_ptr<ArRegister> ar_register, bool wants_colour, std::shared_ptr<SharedMap> shared_map,
          bool joins);
  // Several cameras: a joiner takes the newest snapshot before each frame until it has joined;
  // a camera with a map of its own publishes after keyframes while someone waits.
  void JoinBeforeFrame();
  void ShareAfterFrame(const FrameReport& report);

  const CameraIntrinsics camera_;
  std::unique_ptr<TrackingPipeline> pipeline_;
  std::unique_ptr<ArRegister> register_;
  const bool wants_colour_;
  std::shared_ptr<SharedMap> shared_map_;  // null: a camera alone
  std::optional<MapDeltaBuilder> map_delta_;
  bool waiting_to_join_ = false;
  uint64_t shared_version_ = 0;
  int frames_since_shared_ = 0;
};

}  // namespace marrt
