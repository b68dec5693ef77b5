// The street the `drive` scenario follows (tools/synth/scenario.h): what a car camera sees, in
// contrast to the room of scene.h. An L-shaped road, straight, then a 90-degree left turn, then
// straight again, on a dominant ground plane (asphalt and pavements, one procedural texture per
// 8 m tile), lined on both sides by buildings 5-16 m high with gaps between them and by parked
// cars at the kerb; open sky above (no surface: depth 0). Features stream out at the image
// edges as the camera drives on, and the turn sweeps the view across the facades.
//
// World frame as in scene.h: metres, z up, ground at z = 0. The road's centre line starts at the
// origin heading +x; the turn bends it towards +y.
// Layout for any seed (sizes, gaps and textures vary with it; the centre line does not):
//   road        8 m wide, pavements to 7.5 m from the centre line, ground within 24 m of it;
//               texel 2 cm;
//   buildings   6-14 m wide, 6-10 m deep, 5-16 m high, facades 8-9 m from the centre line,
//               gaps 0-4 m; texel 2 cm;
//   cars        4.2 x 1.8 x 1.5 m boxes 5.6 m from the centre line, about one each 12 m a side;
//               texel 1 cm.
#pragma once

#include <cstdint>

#include <Eigen/Core>

#include "tools/synth/scene.h"

namespace marrt::synth {

// The centre line: `straight_in_m`, a quarter circle of `turn_radius_m` to the left, then
// `straight_out_m`. Beyond both ends it carries on straight (the buildings line it there too).
struct StreetPath {
  double straight_in_m = 15.0;
  double turn_radius_m = 12.0;
  double straight_out_m = 15.0;

  double Length() const;
  // The point at arc length `s_m` (any real: before 0 and after Length() the line goes on
  // straight) and the unit heading there, both in the ground plane.
  Eigen::Vector2d Point(double s_m) const;
  Eigen::Vector2d Heading(double s_m) const;
  // Horizontal distance from `p` to the centre line, taken from `before_m` before its start to
  // `after_m` after its end.
  double Distance(const Eigen::Vector2d& p, double before_m, double after_m) const;
};

// The one street every seed lines with its own buildings.
const StreetPath& DefaultStreet();

// The geometry for `seed`, textures left empty (cheap: for trajectories and ray casts).
Scene BuildStreetGeometry(uint64_t seed);
// Geometry and textures.
Scene BuildStreetScene(uint64_t seed);

}  // namespace marrt::synth
