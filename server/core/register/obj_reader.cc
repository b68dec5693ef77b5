#include "server/core/register/obj_reader.h"

#include <cmath>
#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

absl::string_view StripComment(absl::string_view line) {
  if (const size_t hash = line.find('#'); hash != absl::string_view::npos) line = line.substr(0, hash);
  return absl::StripAsciiWhitespace(line);
}

std::vector<absl::string_view> Tokens(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
}

bool ParseFinite(absl::string_view token, float* out) { return absl::SimpleAtof(token, out) && std::isfinite(*out); }

// `count` floats from tokens[first...]; false if missing or not finite.
bool ParseFloats(const std::vector<absl::string_view>& tokens, size_t first, int count, float* out) {
  if (tokens.size() < first + count) return false;
  for (int i = 0; i < count; ++i) {
    if (!ParseFinite(tokens[first + i], &out[i])) return false;
  }
  return true;
}

absl::StatusOr<std::map<std::string, Eigen::Vector3f>> ParseMtl(absl::string_view mtl_text) {
  std::map<std::string, Eigen::Vector3f> materials;
  std::string current;
  int line_no = 0;
  for (absl::string_view raw : absl::StrSplit(mtl_text, '\n')) {
    ++line_no;
    const std::vector<absl::string_view> t = Tokens(StripComment(raw));
    if (t.empty()) continue;
    if (t[0] == "newmtl") {
      if (t.size() < 2)
        return absl::InvalidArgumentError(absl::StrCat("mtl line ", line_no, ": newmtl without a name"));
      current = std::string(t[1]);
      materials[current] = kDefaultMeshColor;
    } else if (t[0] == "Kd") {
      float kd[3];
      if (!ParseFloats(t, 1, 3, kd)) {
        return absl::InvalidArgumentError(absl::StrCat("mtl line ", line_no, ": Kd needs three finite numbers"));
      }
      if (current.empty()) return absl::InvalidArgumentError(absl::StrCat("mtl line ", line_no, ": Kd before newmtl"));
      materials[current] = Eigen::Vector3f(kd[0], kd[1], kd[2]).cwiseMax(0.0f).cwiseMin(1.0f);
    }
  }
  return materials;
}

// OBJ index (1-based, or negative relative to the `count` seen so far) -> 0-based.
absl::StatusOr<int> ResolveObjIndex(absl::string_view token, int count, const char* what, const char* plural,
                                    int line_no) {
  int index = 0;
  if (!absl::SimpleAtoi(token, &index)) {
    return absl::InvalidArgumentError(
        absl::StrCat("obj line ", line_no, ": ", what, " index '", token, "' is not an integer"));
  }
  if (index == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("obj line ", line_no, ": ", what, " index 0 (OBJ indices start at 1)"));
  }
  const int resolved = index > 0 ? index - 1 : count + index;
  if (resolved < 0 || resolved >= count) {
    return absl::InvalidArgumentError(
        absl::StrCat("obj line ", line_no, ": ", what, " index ", index, " out of range (", count, " ", plural, ")"));
  }
  return resolved;
}

}  // namespace

absl::StatusOr<Mesh> ReadObj(absl::string_view obj_text, absl::string_view mtl_text, const MeshLimits& limits) {
  std::map<std::string, Eigen::Vector3f> materials;
  if (!mtl_text.empty()) {
    MARRT_ASSIGN_OR_RETURN(materials, ParseMtl(mtl_text));
  }

  std::vector<Eigen::Vector3f> v, vn, v_color;
  std::vector<bool> v_has_color;
  std::vector<std::string> material_names;  // index = material id of a corner; -1 none
  int material = -1;
  // (position, normal or -1, material or -1) -> output vertex.
  absl::flat_hash_map<std::tuple<int, int, int>, uint32_t> vertex_of;
  Mesh mesh;
  std::vector<bool> normal_missing;
  std::vector<uint32_t> polygon;
  int line_no = 0;
  for (absl::string_view raw : absl::StrSplit(obj_text, '\n')) {
    ++line_no;
    const std::vector<absl::string_view> t = Tokens(StripComment(raw));
    if (t.empty()) continue;
    const std::string where = absl::StrCat("obj line ", line_no);
    if (t[0] == "v") {
      float p[6];
      if (!ParseFloats(t, 1, 3, p))
        return absl::InvalidArgumentError(absl::StrCat(where, ": v needs three finite numbers"));
      if (static_cast<int>(v.size()) >= limits.max_vertices) {
        return MeshLimitError(where, "vertices", limits.max_vertices, "max_vertices");
      }
      const bool colored = t.size() >= 7;
      if (colored && !ParseFloats(t, 4, 3, p + 3)) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": v colour needs three finite numbers"));
      }
      v.emplace_back(p[0], p[1], p[2]);
      v_color.push_back(colored ? Eigen::Vector3f(p[3], p[4], p[5]).cwiseMax(0.0f).cwiseMin(1.0f) : kDefaultMeshColor);
      v_has_color.push_back(colored);
    } else if (t[0] == "vn") {
      float p[3];
      if (!ParseFloats(t, 1, 3, p))
        return absl::InvalidArgumentError(absl::StrCat(where, ": vn needs three finite numbers"));
      if (static_cast<int>(vn.size()) >= limits.max_vertices) {
        return MeshLimitError(where, "normals", limits.max_vertices, "max_vertices");
      }
      const Eigen::Vector3f n(p[0], p[1], p[2]);
      vn.push_back(n.norm() > 0.0f ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::Zero());
    } else if (t[0] == "usemtl") {
      if (mtl_text.empty()) continue;  // no MTL given: the default colour
      const std::string name = t.size() >= 2 ? std::string(t[1]) : "";
      if (materials.count(name) == 0) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": usemtl '", name, "' is not in the MTL text"));
      }
      material = -1;
      for (size_t i = 0; i < material_names.size(); ++i) {
        if (material_names[i] == name) material = static_cast<int>(i);
      }
      if (material < 0) {
        material = static_cast<int>(material_names.size());
        material_names.push_back(name);
      }
    } else if (t[0] == "f") {
      if (t.size() < 4) return absl::InvalidArgumentError(absl::StrCat(where, ": a face needs at least 3 vertices"));
      polygon.clear();
      for (size_t c = 1; c < t.size(); ++c) {
        const std::vector<absl::string_view> parts = absl::StrSplit(t[c], '/');
        if (parts.size() > 3 || parts[0].empty()) {
          return absl::InvalidArgumentError(
              absl::StrCat(where, ": face corner '", t[c], "' is not v, v/vt, v//vn or v/vt/vn"));
        }
        MARRT_ASSIGN_OR_RETURN(const int pi,
                               ResolveObjIndex(parts[0], static_cast<int>(v.size()), "face", "vertices", line_no));
        int ni = -1;
        if (parts.size() == 3 && !parts[2].empty()) {
          MARRT_ASSIGN_OR_RETURN(ni,
                                 ResolveObjIndex(parts[2], static_cast<int>(vn.size()), "normal", "normals", line_no));
          if (vn[ni].isZero()) ni = -1;  // a zero normal says nothing: computed instead
        }
        const auto key = std::make_tuple(pi, ni, material);
        auto [it, inserted] = vertex_of.try_emplace(key, static_cast<uint32_t>(mesh.positions.size()));
        if (inserted) {
          if (static_cast<int>(mesh.positions.size()) >= limits.max_vertices) {
            return MeshLimitError(where, "vertices", limits.max_vertices, "max_vertices");
          }
          mesh.positions.push_back(v[pi]);
          mesh.normals.push_back(ni >= 0 ? vn[ni] : Eigen::Vector3f::Zero());
          normal_missing.push_back(ni < 0);
          mesh.colors.push_back(material >= 0 ? materials[material_names[material]] : v_color[pi]);
        }
        polygon.push_back(it->second);
      }
      if (mesh.TriangleCount() + polygon.size() - 2 > static_cast<size_t>(limits.max_triangles)) {
        return MeshLimitError(where, "triangles", limits.max_triangles, "max_triangles");
      }
      for (size_t k = 1; k + 1 < polygon.size(); ++k) {
        mesh.indices.insert(mesh.indices.end(), {polygon[0], polygon[k], polygon[k + 1]});
      }
    }
  }
  if (mesh.indices.empty()) return absl::InvalidArgumentError("obj: no faces");
  ComputeNormals(&mesh, normal_missing);
  return mesh;
}

}  // namespace marrt
