// Procedural surface textures for the synthetic scene: layered random blocks, rotated rectangles,
// discs, rings, lines, triangles, crosses and small checkerboards in varied grey and colour
// contrast, drawn large-to-small so every scale from a few centimetres to half a metre carries
// corners for FAST/KLT. Sizes are set in metres through the texel size, so a wall and a box face
// look alike at the same distance. Each seed gives a different pattern; nothing repeats.
// Cost: O(texels * coverage) with coverage about 4; a 1024x1024 texture takes a few milliseconds.
#pragma once

#include <cstdint>

#include <opencv2/core.hpp>

namespace marrt::synth {

struct TextureSpec {
  int width_px = 256;
  int height_px = 256;
  double texel_m = 0.005;  // metres per texel on the surface
  uint64_t seed = 1;
  double shade = 1.0;  // view-independent (Lambertian) brightness factor baked in, (0, 1]
};

// CV_8UC3, BGR, height_px x width_px.
cv::Mat PaintTexture(const TextureSpec& spec);

}  // namespace marrt::synth
