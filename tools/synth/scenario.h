// Camera paths through the synthetic scene (tools/synth/scene.h), each a smooth deterministic
// function of (seed, frame index, frame count): analytic low-frequency motion plus seeded hand
// shake (cubic value noise, so velocities stay continuous). Cameras use the vision convention
// (x right, y down, z forward) and aim near Scene::look_at (loop faces away from it). Measured per-frame steps at
// 120 frames, seed 1 (mean / max):
//   orbit    75 degree arc around the cluster at 3.75-4.25 m radius, 1.3-1.6 m high:
//            44 / 47 mm and 0.65 / 0.74 degree (a phone carried around a table);
//   handheld standing 3.5 m from the cluster, low-frequency sway plus seeded jitter:
//            8 / 14 mm and 0.67 / 1.5 degree, independent of the frame count;
//   forward  walks 3.2 m towards the cluster from 6.5 m with slight sway and step bob:
//            28 / 29 mm and 0.15 / 0.34 degree;
//   rotation pure pan (50 degrees over the sequence), tilt and roll about a fixed centre:
//            0.47 / 0.73 degree, zero translation by design;
//   drive    a car camera along the street of street_scene.h (not the room): 20 m straight,
//            a 90 degree left turn of 12 m radius, 18 m straight (56.8 m), 1.65 m up in the
//            right lane; at 51 frames (10 Hz in the tests, like KITTI) 1.14 m a frame and up
//            to 6 degrees a frame in the turn;
//   loop     once round the cluster and on for a fifth of a turn (1.2 turns of a 3.8 m circle,
//            1.4-1.6 m high), facing out at the walls: the last fifth revisits the first views
//            after everything of them has left the image (loop closure).
// Orbit, forward, rotation, drive and loop span their path over the frame count (shorter sequences move
// more per frame); handheld is defined per frame.
// Except rotation, every path translates from frame 0 on (>= 10 cm within 20 frames) so that
// a monocular tracker can initialise.
#pragma once

#include <cstdint>
#include <string>

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/core/util/rigid3.h"
#include "tools/synth/scene.h"

namespace marrt::synth {

enum class Scenario { kOrbit, kHandheld, kForward, kRotation, kDrive, kLoop };

// "orbit" | "handheld" | "forward" | "rotation" | "drive" | "loop"; an unknown name gets an error listing these.
absl::StatusOr<Scenario> ParseScenario(absl::string_view name);
const char* ScenarioName(Scenario scenario);
// "orbit, handheld, forward, rotation, drive, loop".
std::string ScenarioNames();

// world_from_cam of frame `index` (0 <= index < frames) of the path through `scene`.
Rigid3d ScenarioWorldFromCam(Scenario scenario, const Scene& scene, uint64_t seed, int index, int frames);
// The same at a fractional frame index: between frames (a shutter open over an interval, rows
// read one after the other), and a little beyond the first and the last frame.
Rigid3d ScenarioWorldFromCamAt(Scenario scenario, const Scene& scene, uint64_t seed, double index, int frames);

// The scene a scenario's path runs through: the room (scene.h), or the street for drive
// (street_scene.h). Geometry only, or painted too.
Scene BuildScenarioGeometry(Scenario scenario, uint64_t seed);
Scene BuildScenarioScene(Scenario scenario, uint64_t seed);

}  // namespace marrt::synth
