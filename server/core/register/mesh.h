// Register, the Inserter's virtual content (thesis 4.5.3): triangle meshes with per-vertex
// colours, loaded from OBJ (+ MTL diffuse colours) or PLY text/bytes sent by clients, or built in
// (axes, cube, grid). Parsers treat their input as untrusted: every error says where (line or
// element) and why, and meshes above the limits are refused before anything big is allocated.
// Cost: O(bytes + vertices + triangles), hashing each OBJ face corner once.
#pragma once

#include <cstdint>
#include <vector>
#include "absl/strings/string_view.h"

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace marrt {

struct Mesh {
  std::vector<Eigen::Vector3f> positions;  // model frame
  std::vector<Eigen::Vector3f> normals;    // one per position, unit length
  std::vector<Eigen::Vector3f> colors;     // one per position, linear RGB in [0, 1]
  std::vector<uint32_t> indices;           // triangles, 3 per triangle, into positions

  size_t TriangleCount() const { return indices.size() / 3; }
};

struct MeshLimits {
  int max_vertices = 1 << 20;
  int max_triangles = 1 << 21;

  absl::Status Check() const;
};

// For the readers (obj_reader.h, ply_reader.h): the colour of a vertex whose file gives it none,
// and the error for input above `limits`: "<where>: more than <limit> <what> (limits.<field>)".
inline const Eigen::Vector3f kDefaultMeshColor(0.8f, 0.8f, 0.8f);
absl::Status MeshLimitError(absl::string_view where, absl::string_view what, int limit, absl::string_view field);

// OK when the arrays agree in size, indices are in range, values are finite and the mesh is
// within `limits`; the error names the field ("mesh.indices: index 9 at 4 out of range ...").
absl::Status ValidateMesh(const Mesh& mesh, const MeshLimits& limits = {});

// Area-weighted vertex normals from the triangles, for the vertices with `missing[i]` (all when
// `missing` is empty); a vertex on no triangle (or only degenerate ones) gets +z.
void ComputeNormals(Mesh* mesh, const std::vector<bool>& missing = {});

// Both parsers check `limits` before the reader of their format (obj_reader.h, ply_reader.h) runs
// and validate its mesh after (ValidateMesh).
//
// Wavefront OBJ: `v x y z [r g b]`, `vn`, `f` with `v`, `v/vt`, `v//vn`, `v/vt/vn` corners,
// negative (relative) indices, polygons fanned into triangles, `usemtl` naming a material of
// `mtl_text` whose `Kd` colours the faces after it (default grey 0.8 without one). Other
// statements (vt, o, g, s, mtllib, ...) are ignored. Errors name the line:
// "obj line 12: face index 40 out of range (30 vertices)".
absl::StatusOr<Mesh> ParseObj(absl::string_view obj_text, absl::string_view mtl_text = {},
                              const MeshLimits& limits = {});

// PLY, ascii or binary_little_endian: element vertex with x y z [nx ny nz] [red green blue
// (uchar 0..255, or float 0..1)], element face with a list (uchar/int count, int/uint indices)
// vertex_indices or vertex_index; other elements and properties are read and skipped.
// Polygons are fanned. Errors name the header line or the element that is short.
absl::StatusOr<Mesh> ParsePly(absl::string_view bytes, const MeshLimits& limits = {});

// Built-in models, in model units, flat-shaded (per-face normals):
// three boxes of cross-section length/25 along +x (red), +y (green), +z (blue) from the origin.
Mesh MakeAxes(double length);
// A cube standing on the z = 0 plane, centred over the origin (its base on the anchor's
// surface, never half sunk into it); faces +x red, -x cyan, +y green, -y magenta, +z blue, -z yellow.
Mesh MakeCube(double side);
// `cells` x `cells` square cells on z = 0 centred at the origin, side `size`, drawn as thin grey
// quads (width size/(50 cells)) along the cell lines, normal +z.
Mesh MakeGrid(double size, int cells);

}  // namespace marrt
