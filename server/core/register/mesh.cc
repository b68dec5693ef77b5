#include "server/core/register/mesh.h"

#include <Eigen/Geometry>

#include <cmath>

#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"
#include "server/core/register/obj_reader.h"
#include "server/core/register/ply_reader.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

// Appends a planar quad p0..p3 (counter-clockwise seen from where `normal` points) as two triangles.
void AddQuad(Mesh* mesh, const Eigen::Vector3f (&p)[4], const Eigen::Vector3f& normal, const Eigen::Vector3f& color) {
  const uint32_t base = static_cast<uint32_t>(mesh->positions.size());
  for (const Eigen::Vector3f& q : p) {
    mesh->positions.push_back(q);
    mesh->normals.push_back(normal);
    mesh->colors.push_back(color);
  }
  for (uint32_t i : {0u, 1u, 2u, 0u, 2u, 3u}) mesh->indices.push_back(base + i);
}

// An axis-aligned box; face colours in the order +x, -x, +y, -y, +z, -z.
void AddBox(Mesh* mesh, const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, const Eigen::Vector3f (&colors)[6]) {
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;  // e_b x e_c = e_a
    for (int side = 0; side < 2; ++side) {
      const float sign = side == 0 ? 1.0f : -1.0f;
      Eigen::Vector3f corner[4];
      const float uv[4][2] = {{lo[b], lo[c]}, {hi[b], lo[c]}, {hi[b], hi[c]}, {lo[b], hi[c]}};
      for (int k = 0; k < 4; ++k) {
        const int src = side == 0 ? k : 3 - k;  // reversed on the -a face to stay counter-clockwise
        corner[k][a] = side == 0 ? hi[a] : lo[a];
        corner[k][b] = uv[src][0];
        corner[k][c] = uv[src][1];
      }
      Eigen::Vector3f normal = Eigen::Vector3f::Zero();
      normal[a] = sign;
      AddQuad(mesh, corner, normal, colors[2 * a + side]);
    }
  }
}

}  // namespace

absl::Status MeshLimitError(absl::string_view where, absl::string_view what, int limit, absl::string_view field) {
  return absl::InvalidArgumentError(absl::StrCat(where, ": more than ", limit, " ", what, " (limits.", field, ")"));
}

absl::Status MeshLimits::Check() const {
  if (max_vertices < 3) return InvalidField("max_vertices", absl::StrCat("must be >= 3, got ", max_vertices));
  if (max_triangles < 1) return InvalidField("max_triangles", absl::StrCat("must be >= 1, got ", max_triangles));
  return absl::OkStatus();
}

absl::Status ValidateMesh(const Mesh& mesh, const MeshLimits& limits) {
  MARRT_RETURN_IF_ERROR(PrefixField(limits.Check(), "limits"));
  const size_t n = mesh.positions.size();
  if (n == 0) return InvalidField("mesh.positions", "is empty");
  if (n > static_cast<size_t>(limits.max_vertices)) {
    return InvalidField("mesh.positions",
                        absl::StrCat("has ", n, " vertices, above limits.max_vertices ", limits.max_vertices));
  }
  if (mesh.normals.size() != n) {
    return InvalidField("mesh.normals", absl::StrCat("has ", mesh.normals.size(), " entries for ", n, " positions"));
  }
  if (mesh.colors.size() != n) {
    return InvalidField("mesh.colors", absl::StrCat("has ", mesh.colors.size(), " entries for ", n, " positions"));
  }
  if (mesh.indices.empty() || mesh.indices.size() % 3 != 0) {
    return InvalidField("mesh.indices",
                        absl::StrCat("must hold a positive multiple of 3 indices, has ", mesh.indices.size()));
  }
  if (mesh.TriangleCount() > static_cast<size_t>(limits.max_triangles)) {
    return InvalidField("mesh.indices", absl::StrCat("has ", mesh.TriangleCount(),
                                                     " triangles, above limits.max_triangles ", limits.max_triangles));
  }
  for (size_t i = 0; i < mesh.indices.size(); ++i) {
    if (mesh.indices[i] >= n) {
      return InvalidField("mesh.indices",
                          absl::StrCat("index ", mesh.indices[i], " at ", i, " out of range (", n, " vertices)"));
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (!mesh.positions[i].allFinite())
      return InvalidField("mesh.positions", absl::StrCat("vertex ", i, " is not finite"));
    if (!mesh.normals[i].allFinite()) return InvalidField("mesh.normals", absl::StrCat("normal ", i, " is not finite"));
    if (!mesh.colors[i].allFinite()) return InvalidField("mesh.colors", absl::StrCat("colour ", i, " is not finite"));
  }
  return absl::OkStatus();
}

void ComputeNormals(Mesh* mesh, const std::vector<bool>& missing) {
  const size_t n = mesh->positions.size();
  mesh->normals.resize(n, Eigen::Vector3f::Zero());
  auto wanted = [&](size_t i) { return missing.empty() || (i < missing.size() && missing[i]); };
  std::vector<Eigen::Vector3f> sum(n, Eigen::Vector3f::Zero());
  for (size_t t = 0; t + 2 < mesh->indices.size(); t += 3) {
    const uint32_t a = mesh->indices[t], b = mesh->indices[t + 1], c = mesh->indices[t + 2];
    if (a >= n || b >= n || c >= n) continue;
    // |cross| is twice the triangle's area: larger triangles weigh more.
    const Eigen::Vector3f face =
        (mesh->positions[b] - mesh->positions[a]).cross(mesh->positions[c] - mesh->positions[a]);
    for (uint32_t v : {a, b, c}) sum[v] += face;
  }
  for (size_t i = 0; i < n; ++i) {
    if (!wanted(i)) continue;
    const float norm = sum[i].norm();
    mesh->normals[i] = norm > 0.0f && std::isfinite(norm) ? Eigen::Vector3f(sum[i] / norm) : Eigen::Vector3f::UnitZ();
  }
}

absl::StatusOr<Mesh> ParseObj(absl::string_view obj_text, absl::string_view mtl_text, const MeshLimits& limits) {
  MARRT_RETURN_IF_ERROR(PrefixField(limits.Check(), "limits"));
  MARRT_ASSIGN_OR_RETURN(Mesh mesh, ReadObj(obj_text, mtl_text, limits));
  MARRT_RETURN_IF_ERROR(ValidateMesh(mesh, limits));
  return mesh;
}

absl::StatusOr<Mesh> ParsePly(absl::string_view bytes, const MeshLimits& limits) {
  MARRT_RETURN_IF_ERROR(PrefixField(limits.Check(), "limits"));
  MARRT_ASSIGN_OR_RETURN(Mesh mesh, ReadPly(bytes, limits));
  MARRT_RETURN_IF_ERROR(ValidateMesh(mesh, limits));
  return mesh;
}

Mesh MakeAxes(double length) {
  const float l = static_cast<float>(length), h = static_cast<float>(length / 50.0);  // half the cross-section
  Mesh mesh;
  const Eigen::Vector3f axis_colors[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3f lo = Eigen::Vector3f::Constant(-h), hi = Eigen::Vector3f::Constant(h);
    lo[a] = 0.0f;
    hi[a] = l;
    const Eigen::Vector3f& c = axis_colors[a];
    const Eigen::Vector3f faces[6] = {c, c, c, c, c, c};
    AddBox(&mesh, lo, hi, faces);
  }
  return mesh;
}

Mesh MakeCube(double side) {
  const float h = static_cast<float>(side / 2.0);
  Mesh mesh;
  const Eigen::Vector3f faces[6] = {{1, 0, 0}, {0, 1, 1}, {0, 1, 0}, {1, 0, 1}, {0, 0, 1}, {1, 1, 0}};
  // Base on the anchor's surface (z = 0, z up along the surface normal), centred on it.
  AddBox(&mesh, Eigen::Vector3f(-h, -h, 0.0f), Eigen::Vector3f(h, h, 2.0f * h), faces);
  return mesh;
}

Mesh MakeGrid(double size, int cells) {
  Mesh mesh;
  if (cells < 1) cells = 1;
  const float s = static_cast<float>(size), half = s / 2.0f, w = s / (50.0f * cells) / 2.0f;
  const Eigen::Vector3f grey(0.7f, 0.7f, 0.7f), up = Eigen::Vector3f::UnitZ();
  for (int k = 0; k <= cells; ++k) {
    const float c = -half + s * k / cells;
    const Eigen::Vector3f along_x[4] = {{-half, c - w, 0}, {half, c - w, 0}, {half, c + w, 0}, {-half, c + w, 0}};
    AddQuad(&mesh, along_x, up, grey);
    const Eigen::Vector3f along_y[4] = {{c - w, -half, 0}, {c + w, -half, 0}, {c + w, half, 0}, {c - w, half, 0}};
    AddQuad(&mesh, along_y, up, grey);
  }
  return mesh;
}

}  // namespace marrt
