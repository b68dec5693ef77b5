// Register, the Inserter's virtual content (thesis 4.5.3): the Wavefront OBJ (+ MTL) reader behind
// ParseObj (mesh.h). Reads `v x y z [r g b]`, `vn`, `f` with `v`, `v/vt`, `v//vn`, `v/vt/vn`
// corners (negative indices relative), fans polygons, colours faces from the MTL `Kd` of their
// `usemtl`, and ignores other statements. The input is untrusted: every error names its line, and
// vertices, normals and triangles are counted against the limits before they are stored.
// Cost: O(bytes + vertices + triangles), hashing each face corner once.
#pragma once

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/core/register/mesh.h"

namespace marrt {

// The mesh of `obj_text` with normals (from `vn`, computed where a corner has none), not yet
// validated: ParseObj checks `limits` before and validates the mesh after. `limits` must pass
// Check().
absl::StatusOr<Mesh> ReadObj(absl::string_view obj_text, absl::string_view mtl_text, const MeshLimits& limits);

}  // namespace marrt
