#include "tools/synth/scene.h"

#include <algorithm>
#include <cmath>

#include "tools/synth/procedural_texture.h"
#include "tools/synth/splitmix64.h"

namespace marrt::synth {
namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr double kRoomHalfExtentM = 8.0;
constexpr double kRoomHeightM = 5.0;
constexpr double kRoomTileM = 4.0;
constexpr double kFloorTexelM = 0.006;
constexpr double kWallTexelM = 0.010;
constexpr double kCeilingTexelM = 0.015;

constexpr int kClusterBoxes = 9;
constexpr int kStackedBoxes = 3;
constexpr int kPanels = 3;
constexpr double kClusterRadiusM = 2.8;
constexpr double kClusterTexelM = 0.003;

constexpr int kFarObjects = 8;
constexpr double kFarMinRadiusM = 6.0;
constexpr double kFarClearOfFrontRad = 40.0 * kPi / 180.0;
constexpr double kFarTexelM = 0.008;

bool Overlaps(const Box& b, const std::vector<Box>& others, double gap) {
  for (const Box& o : others) {
    if ((b.centre - o.centre).norm() < b.FootprintRadius() + o.FootprintRadius() + gap) return true;
  }
  return false;
}

double WrapAngle(double a) { return std::remainder(a, 2.0 * kPi); }

Eigen::Vector2d RandomInDisc(SplitMix64& rng, double radius) {
  const double r = radius * std::sqrt(rng.Uniform01()), a = rng.Uniform(0.0, 2.0 * kPi);
  return {r * std::cos(a), r * std::sin(a)};
}

void AddRoom(Scene* scene) {
  const double l = kRoomHalfExtentM, h = kRoomHeightM;
  const Eigen::Vector3d x = Eigen::Vector3d::UnitX(), y = Eigen::Vector3d::UnitY(), z = Eigen::Vector3d::UnitZ();
  AddTiledQuad({-l, -l, 0.0}, 2 * l * x, 2 * l * y, z, kRoomTileM, kFloorTexelM, scene);
  AddTiledQuad({-l, -l, h}, 2 * l * x, 2 * l * y, -z, kRoomTileM, kCeilingTexelM, scene);
  AddTiledQuad({l, -l, 0.0}, 2 * l * y, h * z, -x, kRoomTileM, kWallTexelM, scene);
  AddTiledQuad({-l, -l, 0.0}, 2 * l * y, h * z, x, kRoomTileM, kWallTexelM, scene);
  AddTiledQuad({-l, l, 0.0}, 2 * l * x, h * z, -y, kRoomTileM, kWallTexelM, scene);
  AddTiledQuad({-l, -l, 0.0}, 2 * l * x, h * z, y, kRoomTileM, kWallTexelM, scene);
}

void AddCluster(SplitMix64& rng, Scene* scene) {
  std::vector<Box> placed;
  for (int attempt = 0; attempt < 2000 && static_cast<int>(placed.size()) < kClusterBoxes; ++attempt) {
    Box b;
    b.sx = rng.Uniform(0.3, 1.0);
    b.sy = rng.Uniform(0.3, 1.0);
    b.sz = rng.Uniform(0.25, 1.2);
    b.yaw = rng.Uniform(0.0, kPi);
    b.centre = RandomInDisc(rng, 2.0);
    if (b.centre.norm() + b.FootprintRadius() > kClusterRadiusM - 0.3 || Overlaps(b, placed, 0.08)) continue;
    placed.push_back(b);
  }
  for (const Box& b : placed) AddBox(b, kClusterTexelM, scene);

  // Smaller boxes on top of the first boxes with room for them, inside the parent's footprint.
  int stacked = 0;
  for (const Box& parent : placed) {
    if (stacked == kStackedBoxes) break;
    const double m = std::min(parent.sx, parent.sy);
    if (m < 0.4) continue;
    Box child;
    child.sx = rng.Uniform(0.45, 0.65) * m;
    child.sy = rng.Uniform(0.45, 0.65) * m;
    child.sz = rng.Uniform(0.2, 0.6);
    child.yaw = parent.yaw + rng.Uniform(-0.5, 0.5);
    child.z0 = parent.z0 + parent.sz;
    child.centre = parent.centre + RandomInDisc(rng, 0.9 * (0.5 * m - child.FootprintRadius()));
    AddBox(child, kClusterTexelM, scene);
    ++stacked;
  }

  int panels = 0;
  for (int attempt = 0; attempt < 2000 && panels < kPanels; ++attempt) {
    Box p;
    p.sx = rng.Uniform(0.9, 1.6);
    p.sy = 0.04;
    p.sz = rng.Uniform(0.8, 1.8);
    p.yaw = rng.Uniform(0.0, kPi);
    const double r = rng.Uniform(1.5, 2.3), a = rng.Uniform(0.0, 2.0 * kPi);
    p.centre = {r * std::cos(a), r * std::sin(a)};
    if (p.centre.norm() + p.FootprintRadius() > kClusterRadiusM || Overlaps(p, placed, 0.1)) continue;
    placed.push_back(p);
    AddBox(p, kClusterTexelM, scene);
    ++panels;
  }
}

void AddFarObjects(SplitMix64& rng, Scene* scene) {
  std::vector<Box> placed;
  for (int attempt = 0; attempt < 2000 && static_cast<int>(placed.size()) < kFarObjects; ++attempt) {
    Box b;
    const bool pillar = rng.Bernoulli(0.5);
    b.sx = pillar ? rng.Uniform(0.4, 0.7) : rng.Uniform(0.8, 1.2);
    b.sy = pillar ? rng.Uniform(0.4, 0.7) : rng.Uniform(0.8, 1.2);
    b.sz = pillar ? rng.Uniform(1.5, 4.5) : rng.Uniform(0.6, 1.5);
    b.yaw = rng.Uniform(0.0, kPi);
    const double a = rng.Uniform(0.0, 2.0 * kPi);
    const double r = rng.Uniform(kFarMinRadiusM, kRoomHalfExtentM - 0.1 - b.FootprintRadius());
    b.centre = {r * std::cos(a), r * std::sin(a)};
    if (std::abs(WrapAngle(a - scene->front_azimuth_rad)) < kFarClearOfFrontRad) continue;
    if (std::abs(b.centre.x()) + b.FootprintRadius() > kRoomHalfExtentM - 0.05 ||
        std::abs(b.centre.y()) + b.FootprintRadius() > kRoomHalfExtentM - 0.05 || Overlaps(b, placed, 0.3)) {
      continue;
    }
    placed.push_back(b);
    AddBox(b, kFarTexelM, scene);
  }
}

// Fixed light from above and to one side; ambient keeps faces turned away textured.
double LambertShade(const Eigen::Vector3d& normal) {
  static const Eigen::Vector3d kLight = Eigen::Vector3d(0.35, 0.55, 1.0).normalized();
  return 0.55 + 0.45 * std::max(0.0, normal.dot(kLight));
}

}  // namespace

void AddQuad(Eigen::Vector3d origin, Eigen::Vector3d u, const Eigen::Vector3d& v, const Eigen::Vector3d& facing,
             double texel_m, Scene* scene) {
  if (u.cross(v).dot(facing) < 0.0) {
    origin += u;
    u = -u;
  }
  SceneQuad q;
  q.origin = origin;
  q.u_edge = u;
  q.v_edge = v;
  q.texel_m = texel_m;
  scene->quads.push_back(q);
}

void AddTiledQuad(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                  const Eigen::Vector3d& facing, double tile_m, double texel_m, Scene* scene) {
  const int nu = std::max(1, static_cast<int>(std::ceil(u.norm() / tile_m - 1e-9)));
  const int nv = std::max(1, static_cast<int>(std::ceil(v.norm() / tile_m - 1e-9)));
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      AddQuad(origin + u * (double(i) / nu) + v * (double(j) / nv), u / nu, v / nv, facing, texel_m, scene);
    }
  }
}

void AddBox(const Box& b, double texel_m, Scene* scene) {
  const Eigen::Vector3d ex(std::cos(b.yaw), std::sin(b.yaw), 0.0), ey(-std::sin(b.yaw), std::cos(b.yaw), 0.0);
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d c(b.centre.x(), b.centre.y(), b.z0);
  const Eigen::Vector3d hx = 0.5 * b.sx * ex, hy = 0.5 * b.sy * ey, up = b.sz * ez;
  AddQuad(c + hx - hy, 2.0 * hy, up, ex, texel_m, scene);
  AddQuad(c - hx - hy, 2.0 * hy, up, -ex, texel_m, scene);
  AddQuad(c - hx + hy, 2.0 * hx, up, ey, texel_m, scene);
  AddQuad(c - hx - hy, 2.0 * hx, up, -ey, texel_m, scene);
  AddQuad(c - hx - hy + up, 2.0 * hx, 2.0 * hy, ez, texel_m, scene);
}

int SceneQuad::TextureWidth() const {
  return std::clamp(static_cast<int>(std::lround(u_edge.norm() / texel_m)), 4, 2048);
}
int SceneQuad::TextureHeight() const {
  return std::clamp(static_cast<int>(std::lround(v_edge.norm() / texel_m)), 4, 2048);
}

std::optional<RayHit> Scene::RayCast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const {
  std::optional<RayHit> best;
  for (int i = 0; i < static_cast<int>(quads.size()); ++i) {
    const SceneQuad& q = quads[i];
    const Eigen::Vector3d n = q.u_edge.cross(q.v_edge);
    const double denom = n.dot(direction);
    if (std::abs(denom) < 1e-15) continue;
    const double t = n.dot(q.origin - origin) / denom;
    if (t <= 1e-9 || (best && t >= best->t)) continue;
    const Eigen::Vector3d w = origin + t * direction - q.origin;
    const double a = w.dot(q.u_edge) / q.u_edge.squaredNorm(), b = w.dot(q.v_edge) / q.v_edge.squaredNorm();
    if (a < 0.0 || a > 1.0 || b < 0.0 || b > 1.0) continue;
    best = RayHit{t, i};
  }
  return best;
}

Scene BuildSceneGeometry(uint64_t seed) {
  Scene scene;
  SplitMix64 rng(MixSeed(seed, 1));
  scene.front_azimuth_rad = rng.Uniform(-kPi, kPi);
  scene.room_half_extent_m = kRoomHalfExtentM;
  scene.room_height_m = kRoomHeightM;
  AddRoom(&scene);
  AddCluster(rng, &scene);
  AddFarObjects(rng, &scene);
  return scene;
}

void PaintSceneTextures(uint64_t seed, Scene* scene) {
  for (size_t i = 0; i < scene->quads.size(); ++i) {
    SceneQuad& q = scene->quads[i];
    TextureSpec spec;
    spec.width_px = q.TextureWidth();
    spec.height_px = q.TextureHeight();
    spec.texel_m = 0.5 * (q.u_edge.norm() / spec.width_px + q.v_edge.norm() / spec.height_px);
    spec.seed = MixSeed(seed, 1000 + i);
    spec.shade = LambertShade(q.Normal());
    q.texture = PaintTexture(spec);
  }
}

Scene BuildScene(uint64_t seed) {
  Scene scene = BuildSceneGeometry(seed);
  PaintSceneTextures(seed, &scene);
  return scene;
}

}  // namespace marrt::synth
