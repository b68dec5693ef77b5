// The synthetic world: a closed textured room (floor, four walls, ceiling) holding a cluster of
// boxes of several sizes, some stacked, and thin standing panels around the centre, plus pillars
// and crates near the walls — non-planar, with depths from under a metre to the far wall, and no
// sky, so every view is filled with texture. All geometry is rectangles with one procedural
// texture each (tools/synth/procedural_texture.h); nothing repeats between surfaces.
//
// World frame: metres, right-handed, z up, floor at z = 0, the cluster around the origin.
// Layout for any seed (textures, sizes, positions and the front direction vary with it):
//   room        16 x 16 m, 5 m high; floor texel 6 mm (4 m tiles), walls 10 mm, ceiling 15 mm;
//   cluster     9 boxes 0.3-1.0 m wide, 0.25-1.2 m high, 3 smaller boxes stacked on them and
//               3 panels 0.9-1.6 m wide, 0.8-1.8 m high, 4 cm thick, all within 2.8 m of the
//               origin; texel 3 mm;
//   far objects 8 pillars/crates 6-7.6 m from the origin, none within 40 degrees of the
//               front azimuth (the side the camera paths come from); texel 8 mm.
// Surfaces carry a view-independent Lambertian shade baked into their texture (brightness
// constancy holds across views, as KLT assumes).
#pragma once

#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace marrt::synth {

// The rectangle origin + a * u_edge + b * v_edge, a, b in [0, 1]; u_edge is perpendicular to
// v_edge and u_edge x v_edge points to the side it is seen from. Texture coordinate (a, b);
// texture columns run along u_edge, rows along v_edge.
struct SceneQuad {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u_edge = Eigen::Vector3d::UnitX();
  Eigen::Vector3d v_edge = Eigen::Vector3d::UnitY();
  double texel_m = 0.005;
  cv::Mat texture;  // CV_8UC3 BGR; empty until painted

  Eigen::Vector3d Normal() const { return u_edge.cross(v_edge).normalized(); }
  int TextureWidth() const;   // |u_edge| / texel_m, clamped to [4, 2048]
  int TextureHeight() const;  // |v_edge| / texel_m, clamped to [4, 2048]
};

struct RayHit {
  double t = 0.0;  // hit point = origin + t * direction
  int quad = -1;   // index into Scene::quads
};

struct Scene {
  std::vector<SceneQuad> quads;
  Eigen::Vector3d look_at = Eigen::Vector3d(0.0, 0.0, 0.45);  // where the scenario cameras aim
  double front_azimuth_rad = 0.0;                             // azimuth (from +x about +z) the camera paths start from
  double room_half_extent_m = 8.0;                            // walls at x, y = +-this
  double room_height_m = 5.0;

  // Nearest quad hit at t > 0 along origin + t * direction (direction need not be unit), by
  // brute force over the quads: O(quads). The exact reference the renderer is tested against.
  std::optional<RayHit> RayCast(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;
};

// Building blocks of scene layouts (this room, tools/synth/street_scene.h).
// A rectangle facing `facing` (flipped along u if need be).
void AddQuad(Eigen::Vector3d origin, Eigen::Vector3d u, const Eigen::Vector3d& v, const Eigen::Vector3d& facing,
             double texel_m, Scene* scene);
// The rectangle cut into tiles of at most `tile_m` a side, each with its own texture.
void AddTiledQuad(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, const Eigen::Vector3d& v,
                  const Eigen::Vector3d& facing, double tile_m, double texel_m, Scene* scene);
// An upright box: footprint sx x sy about `centre` turned by `yaw` about +z, from z0 up by sz.
struct Box {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double z0 = 0.0;
  double sx = 1.0, sy = 1.0, sz = 1.0;
  double yaw = 0.0;
  double FootprintRadius() const { return 0.5 * std::hypot(sx, sy); }
};
// The four sides and the top (the bottom always rests on something).
void AddBox(const Box& b, double texel_m, Scene* scene);

// The geometry for `seed`, textures left empty (cheap: for trajectories and ray casts).
Scene BuildSceneGeometry(uint64_t seed);
// Paints every quad's texture, each from its own stream of `seed`.
void PaintSceneTextures(uint64_t seed, Scene* scene);
// Both of the above.
Scene BuildScene(uint64_t seed);

}  // namespace marrt::synth
