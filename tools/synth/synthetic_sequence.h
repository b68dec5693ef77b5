// Synthetic image sequences with exact ground truth, for tests, benchmarks and demos: a textured
// non-planar room scene (tools/synth/scene.h) seen along one of four camera paths
// (tools/synth/scenario.h), rendered headless with OpenGL ES 3 (tools/synth/gl_scene_renderer.h).
//
// Camera: pinhole, no distortion, fx = fy from a 60 degree horizontal field of view
// (fx = (width / 2) / tan(30 deg)), cx = width / 2, cy = height / 2, in OpenCV's convention
// (pixel (i, j)'s centre at (i, j)): a world point X lands at K (R X + t) with
// cam_from_world = world_from_cam.Inverse(), to well under 0.1 px.
// Poses: world_from_cam; world z up, floor z = 0, metres; camera x right, y down, z forward.
// depth_m: z in the camera frame of the surface hit by the ray through each pixel centre
// (exact, not averaged across edges), 0 where no surface (never, inside the closed room).
//
// Every frame is a pure function of (options, index): rendering, noise and blur are seeded.
// Create() takes ~0.7 s (16 Mtexel of textures painted on the CPU and uploaded); Render()
// 110-170 ms a 640x480 frame on llvmpipe with 2 cores (see gl_scene_renderer.h). Not thread-safe; it owns an EGL
// context (made current on each Render()).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "server/core/camera/camera_intrinsics.h"
#include "server/core/util/rigid3.h"
#include "server/core/util/trajectory_io.h"
#include "tools/synth/camera_shutter.h"
#include "tools/synth/gl_scene_renderer.h"
#include "tools/synth/scenario.h"
#include "tools/synth/scene.h"

namespace marrt::synth {

struct SynthOptions {
  std::string scenario = "orbit";  // orbit | handheld | forward | rotation | drive
  int frames = 120;
  int width = 640, height = 480;
  uint64_t seed = 1;
  double noise_sigma = 0.0;  // additive Gaussian pixel noise (grey levels), seeded
  double blur_sigma = 0.0;   // Gaussian blur, pixels
  double fps = 30.0;         // timestamps are index / fps
  int supersample = 3;       // anti-aliasing: odd samples per pixel side (see gl_scene_renderer.h)
  // Footage-like degradations: motion blur and rolling shutter (camera_shutter.h: with either,
  // each frame is shutter.samples renders at supersample 1, the time samples doing the
  // anti-aliasing), and auto-exposure swings (ExposureGain in image_degradation.h, the gain
  // between 1 / (1 + exposure_swing) and 1 + exposure_swing).
  ShutterOptions shutter;
  double exposure_swing = 0.0;

  // InvalidField naming the bad field ("frames: must be ...", see server/core/util/field_error.h);
  // an unknown scenario lists the valid ones.
  absl::Status Check() const;
};

// Degradations at the strength of a phone filming indoors at 30 fps: rows exposed for half the
// frame interval (16 ms), read out over 70 % of it (23 ms, top to bottom), auto-exposure swinging
// the gain within 1.25x either way, read noise of 2 grey levels.
void ApplyFootageDegradations(SynthOptions* options);

struct SynthFrame {
  int index = 0;
  double timestamp_s = 0.0;
  cv::Mat image;    // CV_8UC3, BGR
  cv::Mat depth_m;  // CV_32F, metres along the optical axis (z in the camera frame), 0 where no surface
  Rigid3d world_from_cam;
};

// The intrinsics every sequence of this size uses (see the header comment).
CameraIntrinsics SynthIntrinsics(int width, int height);

class SyntheticSequence {
 public:
  static absl::StatusOr<std::unique_ptr<SyntheticSequence>> Create(const SynthOptions& options);

  const CameraIntrinsics& intrinsics() const { return intrinsics_; }  // pinhole, no distortion
  int num_frames() const { return options_.frames; }
  const SynthOptions& options() const { return options_; }
  // The scene's geometry (textures released after upload), e.g. for ray casts in tests.
  const Scene& scene() const { return scene_; }
  std::string renderer_name() const { return renderer_->RendererName(); }

  // OutOfRange outside [0, num_frames()).
  absl::StatusOr<SynthFrame> Render(int index);  // deterministic for (options, index)
  Trajectory GroundTruth() const;                // world_from_cam for every frame

 private:
  SyntheticSequence() = default;

  SynthOptions options_;
  Scenario scenario_ = Scenario::kOrbit;
  CameraIntrinsics intrinsics_;
  Scene scene_;
  Trajectory ground_truth_;
  std::unique_ptr<GlSceneRenderer> renderer_;
  std::optional<ShutterPlan> shutter_;  // with motion blur or a rolling shutter
};

}  // namespace marrt::synth
