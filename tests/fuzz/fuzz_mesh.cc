// libFuzzer target: a mesh from the network (open.models[].mesh_data) through the OBJ and PLY
// readers, with the limits a server applies, and the result through ValidateMesh. Must never
// crash, hang or allocate beyond the limits.
#include <cstddef>
#include <cstdint>

#include "absl/strings/string_view.h"
#include "server/core/register/mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  marrt::MeshLimits limits;
  limits.max_vertices = 1 << 14;
  limits.max_triangles = 1 << 15;
  const absl::string_view bytes(reinterpret_cast<const char*>(data), size);
  for (const auto& mesh : {marrt::ParseObj(bytes, {}, limits), marrt::ParsePly(bytes, limits)}) {
    if (mesh.ok()) (void)marrt::ValidateMesh(*mesh, limits);
  }
  return 0;
}
