// Register, the Inserter's virtual content (thesis 4.5.3): the PLY reader behind ParsePly
// (mesh.h). Reads ascii and binary_little_endian files: element vertex with x y z [nx ny nz]
// [red green blue (uchar 0..255, or float 0..1)], element face with a list vertex_indices (or
// vertex_index); other elements and properties are read and skipped, polygons fanned. The input
// is untrusted: the header's element counts are held against the limits before anything sized by
// them is allocated, lists hold at most 1024 items, and every error names the header line or the
// element where the data is wrong or ends. Cost: O(bytes + vertices + triangles).
#pragma once

#include "absl/status/statusor.h"
#include "absl/strings/string_view.h"
#include "server/core/register/mesh.h"

namespace marrt {

// The mesh of `bytes` with normals (from nx ny nz, computed where a vertex has none), not yet
// validated: ParsePly checks `limits` before and validates the mesh after. `limits` must pass
// Check().
absl::StatusOr<Mesh> ReadPly(absl::string_view bytes, const MeshLimits& limits);

}  // namespace marrt
