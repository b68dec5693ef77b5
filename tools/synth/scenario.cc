#include "tools/synth/scenario.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "absl/strings/str_cat.h"
#include "server/core/util/field_error.h"
#include "tools/synth/splitmix64.h"
#include "tools/synth/street_scene.h"

namespace marrt::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

constexpr Scenario kAllScenarios[] = {Scenario::kOrbit,    Scenario::kHandheld, Scenario::kForward,
                                      Scenario::kRotation, Scenario::kDrive,    Scenario::kLoop};

// C1-continuous value noise in about [-1, 1]: seeded knots at integer x, Catmull-Rom between.
double SmoothNoise(uint64_t seed, uint64_t channel, double x) {
  const double k = std::floor(x), f = x - k;
  double v[4];
  for (int i = 0; i < 4; ++i) {
    const int64_t knot = static_cast<int64_t>(k) + i - 1;
    SplitMix64 rng(MixSeed(MixSeed(seed, channel), static_cast<uint64_t>(knot)));
    v[i] = rng.Uniform(-1.0, 1.0);
  }
  return 0.5 * (2.0 * v[1] + (-v[0] + v[2]) * f + (2.0 * v[0] - 5.0 * v[1] + 4.0 * v[2] - v[3]) * f * f +
                (-v[0] + 3.0 * v[1] - 3.0 * v[2] + v[3]) * f * f * f);
}

Eigen::Vector3d SmoothNoise3(uint64_t seed, uint64_t channel, double x) {
  return {SmoothNoise(seed, channel, x), SmoothNoise(seed, channel + 1, x), SmoothNoise(seed, channel + 2, x)};
}

// A seeded phase in [0, 2 pi).
double Phase(uint64_t seed, uint64_t channel) { return SplitMix64(MixSeed(seed, channel)).Uniform(0.0, 2.0 * kPi); }

Eigen::Vector3d Horizontal(double azimuth) { return {std::cos(azimuth), std::sin(azimuth), 0.0}; }

// The point `radius` from the scene's look-at point (in the floor plane) along `azimuth`, at
// `height` above the floor.
Eigen::Vector3d AroundScene(const Scene& scene, double azimuth, double radius, double height) {
  return Eigen::Vector3d(scene.look_at.x(), scene.look_at.y(), height) + radius * Horizontal(azimuth);
}

// Camera at `eye` with +z towards `target`, +x level (horizon horizontal), +y down.
Eigen::Matrix3d LookAtRotation(const Eigen::Vector3d& eye, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_cam_rotation;
  world_from_cam_rotation << x, y, z;
  return world_from_cam_rotation;
}

// Rotation about the camera's own axes by small (pan, tilt, roll) angles, radians.
Eigen::Matrix3d CamRotation(const Eigen::Vector3d& pan_tilt_roll) {
  return (Eigen::AngleAxisd(pan_tilt_roll.x(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(pan_tilt_roll.y(), Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(pan_tilt_roll.z(), Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

// Hand shake: cubic value noise of `amplitude_m` and `amplitude_deg` a channel, a knot every
// `period` frames.
struct Shake {
  Eigen::Vector3d offset_m;
  Eigen::Vector3d angles_rad;
};
Shake HandShake(uint64_t seed, double frame, double period, double amplitude_m, double amplitude_deg) {
  return {amplitude_m * SmoothNoise3(seed, 10, frame / period),
          amplitude_deg * kDeg * SmoothNoise3(seed, 20, frame / period)};
}

Rigid3d Orbit(const Scene& scene, uint64_t seed, double index, double s) {
  const double direction = (MixSeed(seed, 2) & 1) ? 1.0 : -1.0;
  const double azimuth = scene.front_azimuth_rad + direction * 75.0 * kDeg * s;
  const double radius = 4.0 + 0.25 * std::sin(2.0 * kPi * 0.6 * s + Phase(seed, 3));
  const double height = 1.45 + 0.15 * std::sin(2.0 * kPi * 0.8 * s + Phase(seed, 4));
  const Shake shake = HandShake(seed, index, 4.0, 0.002, 0.15);
  const Eigen::Vector3d eye = AroundScene(scene, azimuth, radius, height) + shake.offset_m;
  const Eigen::Vector3d target =
      scene.look_at + Eigen::Vector3d(0.15, 0.15, 0.08).cwiseProduct(SmoothNoise3(seed, 30, 2.0 * s));
  const Eigen::Vector3d roll(0.0, 0.0, 2.0 * kDeg * std::sin(2.0 * kPi * 0.7 * s + Phase(seed, 5)));
  return Rigid3d(Eigen::Matrix3d(LookAtRotation(eye, target) * CamRotation(roll + shake.angles_rad)), eye);
}

Rigid3d Handheld(const Scene& scene, uint64_t seed, double index) {
  const double i = index;
  const double azimuth = scene.front_azimuth_rad + 20.0 * kDeg;
  const Eigen::Vector3d stand = AroundScene(scene, azimuth, 3.5, 1.5);
  const Eigen::Vector3d right = Horizontal(azimuth + kPi / 2);
  const Shake shake = HandShake(seed, i, 4.0, 0.003, 1.0);
  // A deliberate sideways drift (~1 cm a frame at the start) gives the tracker its baseline.
  const Eigen::Vector3d eye = stand + 0.15 * std::sin(2.0 * kPi * i / 90.0) * right +
                              Eigen::Vector3d(0.22, 0.22, 0.08).cwiseProduct(SmoothNoise3(seed, 40, i / 40.0)) +
                              shake.offset_m;
  const Eigen::Vector3d target = scene.look_at + 0.25 * SmoothNoise3(seed, 50, i / 60.0);
  const Eigen::Vector3d sway = 10.0 * kDeg * SmoothNoise3(seed, 60, i / 25.0);
  return Rigid3d(Eigen::Matrix3d(LookAtRotation(eye, target) * CamRotation(sway + shake.angles_rad)), eye);
}

Rigid3d Forward(const Scene& scene, uint64_t seed, double index, double s) {
  const double azimuth = scene.front_azimuth_rad;
  const Eigen::Vector3d side = Horizontal(azimuth + kPi / 2);
  const double distance = 6.5 - 3.2 * s;
  const Shake shake = HandShake(seed, index, 4.0, 0.002, 0.15);
  const double bob = 0.015 * std::sin(2.0 * kPi * index / 16.0);  // a step every 16 frames
  const Eigen::Vector3d eye = AroundScene(scene, azimuth, distance, 1.5 + bob) +
                              0.10 * std::sin(2.0 * kPi * 1.5 * s + Phase(seed, 6)) * side + shake.offset_m;
  const Eigen::Vector3d target = scene.look_at + 0.3 * std::sin(2.0 * kPi * 0.7 * s + Phase(seed, 7)) * side;
  return Rigid3d(Eigen::Matrix3d(LookAtRotation(eye, target) * CamRotation(shake.angles_rad)), eye);
}

Rigid3d Rotation(const Scene& scene, uint64_t seed, double index, double s) {
  const Eigen::Vector3d eye = AroundScene(scene, scene.front_azimuth_rad - 15.0 * kDeg, 3.6, 1.5);
  const double direction = (MixSeed(seed, 8) & 1) ? 1.0 : -1.0;
  const double pan = -direction * 25.0 * kDeg * std::cos(kPi * s);
  const double tilt = 6.0 * kDeg * std::sin(2.0 * kPi * 0.9 * s + Phase(seed, 9));
  const double roll = 1.5 * kDeg * std::sin(2.0 * kPi * 0.6 * s + Phase(seed, 10));
  const Shake shake = HandShake(seed, index, 4.0, 0.0, 0.1);
  const Eigen::Matrix3d rotation = Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                   LookAtRotation(eye, scene.look_at) *
                                   CamRotation(Eigen::Vector3d(0.0, tilt, roll) + shake.angles_rad);
  return Rigid3d(rotation, eye);
}

// The drive's speed along the street, relative to the straights': 0.4 in the turn (a car slows
// to take it), easing in and out over the 8 m before and after it.
double DriveSpeed(const StreetPath& street, double arc_m) {
  constexpr double kTurnSpeed = 0.4, kEaseM = 8.0;
  const double before = street.straight_in_m - arc_m;
  const double after = arc_m - (street.straight_in_m + 0.5 * kPi * street.turn_radius_m);
  const double outside = std::clamp(std::max(before, after) / kEaseM, 0.0, 1.0);
  const double ease = outside * outside * (3.0 - 2.0 * outside);  // smoothstep
  return kTurnSpeed + (1.0 - kTurnSpeed) * ease;
}

// The arc length reached at progress `s` (0..1 of the drive's time).
double DriveArc(const StreetPath& street, double s) {
  constexpr int kSteps = 2000;
  const double step = street.Length() / kSteps;
  std::vector<double> time(kSteps + 1, 0.0);  // time to reach arc step k, straight speed 1
  for (int k = 0; k < kSteps; ++k) time[k + 1] = time[k] + step / DriveSpeed(street, (k + 0.5) * step);
  const double t = s * time[kSteps];
  if (t <= 0.0) return t;  // before the start and after the end, at the straights' speed
  if (t >= time[kSteps]) return street.Length() + (t - time[kSteps]);
  const int k = static_cast<int>(std::upper_bound(time.begin(), time.end(), t) - time.begin()) - 1;
  if (k >= kSteps) return street.Length();
  return (k + (t - time[k]) / (time[k + 1] - time[k])) * step;
}

// A car camera 1.65 m up in the right lane of the street (street_scene.h), slowing for the turn,
// looking along the road a few metres ahead (so it turns in smoothly), pitched 2 degrees down,
// with the small shake of a running engine.
Rigid3d Drive(uint64_t seed, double index, double s) {
  const StreetPath& street = DefaultStreet();
  const double arc = DriveArc(street, s);
  const Eigen::Vector2d on_line = street.Point(arc);
  const Eigen::Vector2d ahead = (street.Point(arc + 4.0) - on_line).normalized();
  const Eigen::Vector2d right(ahead.y(), -ahead.x());
  const Eigen::Vector2d lane = on_line + 1.8 * right;
  const Shake shake = HandShake(seed, index, 2.0, 0.005, 0.1);
  const Eigen::Vector3d eye = Eigen::Vector3d(lane.x(), lane.y(), 1.65) + shake.offset_m;
  const Eigen::Vector3d target = eye + Eigen::Vector3d(ahead.x(), ahead.y(), -std::tan(2.0 * kDeg));
  return Rigid3d(Eigen::Matrix3d(LookAtRotation(eye, target) * CamRotation(shake.angles_rad)), eye);
}

// A walk once round the room and on past the start (kLoopTurns turns): the camera circles the
// cluster at 3.8 m, 1.5 m up, facing out towards the walls and the far objects, so that after a
// quarter turn nothing of the first view is in sight and the last frames see it again.
constexpr double kLoopTurns = 1.2;
Rigid3d Loop(const Scene& scene, uint64_t seed, double index, double s) {
  const double direction = (MixSeed(seed, 11) & 1) ? 1.0 : -1.0;
  const double turned = 2.0 * kPi * kLoopTurns * s;  // radians walked round
  const double azimuth = scene.front_azimuth_rad + kPi + direction * turned;
  const Shake shake = HandShake(seed, index, 4.0, 0.003, 0.3);
  // Up and down twice a turn: on the second time round the camera is where it was.
  const double height = 1.5 + 0.1 * std::sin(2.0 * turned + Phase(seed, 12));
  const Eigen::Vector3d eye = AroundScene(scene, azimuth, 3.8, height) + shake.offset_m;
  const Eigen::Vector3d target = eye + Horizontal(azimuth) - Eigen::Vector3d(0.0, 0.0, std::tan(5.0 * kDeg));
  return Rigid3d(Eigen::Matrix3d(LookAtRotation(eye, target) * CamRotation(shake.angles_rad)), eye);
}

}  // namespace

absl::StatusOr<Scenario> ParseScenario(absl::string_view name) {
  for (Scenario s : kAllScenarios) {
    if (name == ScenarioName(s)) return s;
  }
  return InvalidField("scenario", absl::StrCat("'", name, "' is unknown; valid: ", ScenarioNames()));
}

const char* ScenarioName(Scenario scenario) {
  switch (scenario) {
    case Scenario::kOrbit: return "orbit";
    case Scenario::kHandheld: return "handheld";
    case Scenario::kForward: return "forward";
    case Scenario::kRotation: return "rotation";
    case Scenario::kDrive: return "drive";
    case Scenario::kLoop: return "loop";
  }
  return "?";
}

std::string ScenarioNames() {
  std::string out;
  for (Scenario s : kAllScenarios) absl::StrAppend(&out, out.empty() ? "" : ", ", ScenarioName(s));
  return out;
}

Rigid3d ScenarioWorldFromCam(Scenario scenario, const Scene& scene, uint64_t seed, int index, int frames) {
  return ScenarioWorldFromCamAt(scenario, scene, seed, static_cast<double>(index), frames);
}

Rigid3d ScenarioWorldFromCamAt(Scenario scenario, const Scene& scene, uint64_t seed, double index, int frames) {
  const double s = frames > 1 ? index / (frames - 1) : 0.0;  // progress, 0..1 (beyond, the path goes on)
  switch (scenario) {
    case Scenario::kOrbit: return Orbit(scene, seed, index, s);
    case Scenario::kHandheld: return Handheld(scene, seed, index);
    case Scenario::kForward: return Forward(scene, seed, index, s);
    case Scenario::kRotation: return Rotation(scene, seed, index, s);
    case Scenario::kDrive: return Drive(seed, index, s);
    case Scenario::kLoop: return Loop(scene, seed, index, s);
  }
  return Rigid3d();
}

Scene BuildScenarioGeometry(Scenario scenario, uint64_t seed) {
  return scenario == Scenario::kDrive ? BuildStreetGeometry(seed) : BuildSceneGeometry(seed);
}

Scene BuildScenarioScene(Scenario scenario, uint64_t seed) {
  Scene scene = BuildScenarioGeometry(scenario, seed);
  PaintSceneTextures(seed, &scene);
  return scene;
}

}  // namespace marrt::synth
