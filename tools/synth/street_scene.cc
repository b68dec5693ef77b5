#include "tools/synth/street_scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tools/synth/splitmix64.h"

namespace marrt::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr double kGroundTileM = 8.0;
constexpr double kGroundTexelM = 0.02;
constexpr double kGroundReachM = 24.0;  // ground tiles whose centre lies within this of the centre line
constexpr double kFacadeMinM = 8.0, kFacadeMaxM = 9.0;
constexpr double kBuildingTexelM = 0.02;
constexpr double kKerbClearM = 7.5;  // nothing but cars nearer the centre line than this
constexpr double kCarOffsetM = 5.6;
constexpr double kCarTexelM = 0.01;
constexpr double kBeforeM = 10.0;  // how far the street goes on before its start, and after its end
constexpr double kAfterM = 45.0;

Eigen::Vector2d Left(const Eigen::Vector2d& heading) { return {-heading.y(), heading.x()}; }

void AddGround(const StreetPath& path, Scene* scene) {
  const double lo_x = -kBeforeM - kGroundReachM, hi_x = path.straight_in_m + path.turn_radius_m + kGroundReachM;
  const double lo_y = -kGroundReachM, hi_y = path.turn_radius_m + path.straight_out_m + kAfterM + kGroundReachM;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  for (double x = lo_x; x < hi_x; x += kGroundTileM) {
    for (double y = lo_y; y < hi_y; y += kGroundTileM) {
      const Eigen::Vector2d centre(x + 0.5 * kGroundTileM, y + 0.5 * kGroundTileM);
      if (path.Distance(centre, kBeforeM, kAfterM) > kGroundReachM) continue;
      AddQuad({x, y, 0.0}, kGroundTileM * Eigen::Vector3d::UnitX(), kGroundTileM * Eigen::Vector3d::UnitY(), z,
              kGroundTexelM, scene);
    }
  }
}

bool ClearOfStreet(const StreetPath& path, const Box& b, double clear_m) {
  const Eigen::Vector2d ex(std::cos(b.yaw), std::sin(b.yaw)), ey(-std::sin(b.yaw), std::cos(b.yaw));
  for (double i : {-0.5, 0.0, 0.5}) {
    for (double j : {-0.5, 0.0, 0.5}) {
      if (path.Distance(b.centre + i * b.sx * ex + j * b.sy * ey, kBeforeM, kAfterM) < clear_m) return false;
    }
  }
  return true;
}

bool Overlaps(const Box& b, const std::vector<Box>& others) {
  for (const Box& o : others) {
    if ((b.centre - o.centre).norm() < b.FootprintRadius() + o.FootprintRadius()) return true;
  }
  return false;
}

// Buildings along one side (+1 left, -1 right), front to back along the centre line.
void AddBuildings(const StreetPath& path, double side, SplitMix64& rng, std::vector<Box>* placed, Scene* scene) {
  for (double s = -kBeforeM; s < path.Length() + kAfterM;) {
    Box b;
    b.sx = rng.Uniform(6.0, 14.0);  // along the street
    b.sy = rng.Uniform(6.0, 10.0);  // away from it
    b.sz = rng.Uniform(5.0, 16.0);
    const double mid = s + 0.5 * b.sx;
    const Eigen::Vector2d heading = path.Heading(mid);
    b.yaw = std::atan2(heading.y(), heading.x());
    b.centre = path.Point(mid) + side * (rng.Uniform(kFacadeMinM, kFacadeMaxM) + 0.5 * b.sy) * Left(heading);
    if (ClearOfStreet(path, b, kKerbClearM) && !Overlaps(b, *placed)) {
      placed->push_back(b);
      AddBox(b, kBuildingTexelM, scene);
    }
    s += b.sx + rng.Uniform(0.0, 4.0);
  }
}

void AddCars(const StreetPath& path, double side, SplitMix64& rng, std::vector<Box>* placed, Scene* scene) {
  for (double s = -kBeforeM; s < path.Length() + kAfterM; s += rng.Uniform(8.0, 16.0)) {
    Box car;
    car.sx = 4.2;
    car.sy = 1.8;
    car.sz = 1.5;
    const Eigen::Vector2d heading = path.Heading(s);
    car.yaw = std::atan2(heading.y(), heading.x());
    car.centre = path.Point(s) + side * kCarOffsetM * Left(heading);
    if (ClearOfStreet(path, car, kCarOffsetM - 1.2) && !Overlaps(car, *placed)) {
      placed->push_back(car);
      AddBox(car, kCarTexelM, scene);
    }
  }
}

}  // namespace

double StreetPath::Length() const { return straight_in_m + 0.5 * kPi * turn_radius_m + straight_out_m; }

Eigen::Vector2d StreetPath::Point(double s_m) const {
  const double turn = 0.5 * kPi * turn_radius_m;
  if (s_m <= straight_in_m) return {s_m, 0.0};
  if (s_m <= straight_in_m + turn) {
    const double a = (s_m - straight_in_m) / turn_radius_m;  // angle turned
    return {straight_in_m + turn_radius_m * std::sin(a), turn_radius_m * (1.0 - std::cos(a))};
  }
  return {straight_in_m + turn_radius_m, turn_radius_m + (s_m - straight_in_m - turn)};
}

Eigen::Vector2d StreetPath::Heading(double s_m) const {
  const double turn = 0.5 * kPi * turn_radius_m;
  if (s_m <= straight_in_m) return {1.0, 0.0};
  if (s_m <= straight_in_m + turn) {
    const double a = (s_m - straight_in_m) / turn_radius_m;
    return {std::cos(a), std::sin(a)};
  }
  return {0.0, 1.0};
}

double StreetPath::Distance(const Eigen::Vector2d& p, double before_m, double after_m) const {
  // Sampled every 0.25 m: exact enough for a layout.
  double best = std::numeric_limits<double>::infinity();
  for (double s = -before_m; s <= Length() + after_m; s += 0.25) best = std::min(best, (Point(s) - p).norm());
  return best;
}

const StreetPath& DefaultStreet() {
  static const StreetPath kStreet;
  return kStreet;
}

Scene BuildStreetGeometry(uint64_t seed) {
  Scene scene;
  SplitMix64 rng(MixSeed(seed, 77));
  const StreetPath& path = DefaultStreet();
  scene.look_at = Eigen::Vector3d(path.straight_in_m, path.turn_radius_m, 1.5);  // the turn's centre
  scene.front_azimuth_rad = kPi;                                                 // the drive comes from -x
  scene.room_half_extent_m = path.Length() + kAfterM;
  scene.room_height_m = 16.0;
  AddGround(path, &scene);
  // Cars stand in front of the facades by construction: each kind only avoids its own.
  std::vector<Box> buildings, cars;
  AddBuildings(path, -1.0, rng, &buildings, &scene);
  AddBuildings(path, 1.0, rng, &buildings, &scene);
  AddCars(path, -1.0, rng, &cars, &scene);
  AddCars(path, 1.0, rng, &cars, &scene);
  return scene;
}

Scene BuildStreetScene(uint64_t seed) {
  Scene scene = BuildStreetGeometry(seed);
  PaintSceneTextures(seed, &scene);
  return scene;
}

}  // namespace marrt::synth
