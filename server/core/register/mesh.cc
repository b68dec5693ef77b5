#include "server/core/register/mesh.h"

#include <Eigen/Geometry>

#include <cmath>
#include <cstring>
#include <map>
#include <string>
#include <tuple>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/string_view.h"
#include "server/core/util/field_error.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

const Eigen::Vector3f kDefaultColor(0.8f, 0.8f, 0.8f);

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

absl::string_view StripComment(absl::string_view line) {
  if (const size_t hash = line.find('#'); hash != absl::string_view::npos) line = line.substr(0, hash);
  return absl::StripAsciiWhitespace(line);
}

std::vector<absl::string_view> Tokens(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
}

bool ParseFinite(absl::string_view token, float* out) {
  return absl::SimpleAtof(token, out) && std::isfinite(*out);
}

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
      if (t.size() < 2) return absl::InvalidArgumentError(absl::StrCat("mtl line ", line_no, ": newmtl without a name"));
      current = std::string(t[1]);
      materials[current] = kDefaultColor;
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
    return absl::InvalidArgumentError(absl::StrCat("obj line ", line_no, ": ", what, " index '", token, "' is not an integer"));
  }
  if (index == 0) {
    return absl::InvalidArgumentError(absl::StrCat("obj line ", line_no, ": ", what, " index 0 (OBJ indices start at 1)"));
  }
  const int resolved = index > 0 ? index - 1 : count + index;
  if (resolved < 0 || resolved >= count) {
    return absl::InvalidArgumentError(
        absl::StrCat("obj line ", line_no, ": ", what, " index ", index, " out of range (", count, " ", plural, ")"));
  }
  return resolved;
}

absl::Status TooMany(const std::string& where, const char* what, int limit, const char* field) {
  return absl::InvalidArgumentError(absl::StrCat(where, ": more than ", limit, " ", what, " (limits.", field, ")"));
}

}  // namespace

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
    return InvalidField("mesh.positions", absl::StrCat("has ", n, " vertices, above limits.max_vertices ", limits.max_vertices));
  }
  if (mesh.normals.size() != n) {
    return InvalidField("mesh.normals", absl::StrCat("has ", mesh.normals.size(), " entries for ", n, " positions"));
  }
  if (mesh.colors.size() != n) {
    return InvalidField("mesh.colors", absl::StrCat("has ", mesh.colors.size(), " entries for ", n, " positions"));
  }
  if (mesh.indices.empty() || mesh.indices.size() % 3 != 0) {
    return InvalidField("mesh.indices", absl::StrCat("must hold a positive multiple of 3 indices, has ", mesh.indices.size()));
  }
  if (mesh.TriangleCount() > static_cast<size_t>(limits.max_triangles)) {
    return InvalidField("mesh.indices", absl::StrCat("has ", mesh.TriangleCount(), " triangles, above limits.max_triangles ",
                                                     limits.max_triangles));
  }
  for (size_t i = 0; i < mesh.indices.size(); ++i) {
    if (mesh.indices[i] >= n) {
      return InvalidField("mesh.indices", absl::StrCat("index ", mesh.indices[i], " at ", i, " out of range (", n, " vertices)"));
    }
  }
  for (size_t i = 0; i < n; ++i) {
    if (!mesh.positions[i].allFinite()) return InvalidField("mesh.positions", absl::StrCat("vertex ", i, " is not finite"));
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
    const Eigen::Vector3f face = (mesh->positions[b] - mesh->positions[a]).cross(mesh->positions[c] - mesh->positions[a]);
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
      if (!ParseFloats(t, 1, 3, p)) return absl::InvalidArgumentError(absl::StrCat(where, ": v needs three finite numbers"));
      if (static_cast<int>(v.size()) >= limits.max_vertices) return TooMany(where, "vertices", limits.max_vertices, "max_vertices");
      const bool colored = t.size() >= 7;
      if (colored && !ParseFloats(t, 4, 3, p + 3)) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": v colour needs three finite numbers"));
      }
      v.emplace_back(p[0], p[1], p[2]);
      v_color.push_back(colored ? Eigen::Vector3f(p[3], p[4], p[5]).cwiseMax(0.0f).cwiseMin(1.0f) : kDefaultColor);
      v_has_color.push_back(colored);
    } else if (t[0] == "vn") {
      float p[3];
      if (!ParseFloats(t, 1, 3, p)) return absl::InvalidArgumentError(absl::StrCat(where, ": vn needs three finite numbers"));
      if (static_cast<int>(vn.size()) >= limits.max_vertices) return TooMany(where, "normals", limits.max_vertices, "max_vertices");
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
          return absl::InvalidArgumentError(absl::StrCat(where, ": face corner '", t[c], "' is not v, v/vt, v//vn or v/vt/vn"));
        }
        MARRT_ASSIGN_OR_RETURN(const int pi, ResolveObjIndex(parts[0], static_cast<int>(v.size()), "face", "vertices", line_no));
        int ni = -1;
        if (parts.size() == 3 && !parts[2].empty()) {
          MARRT_ASSIGN_OR_RETURN(ni, ResolveObjIndex(parts[2], static_cast<int>(vn.size()), "normal", "normals", line_no));
          if (vn[ni].isZero()) ni = -1;  // a zero normal says nothing: computed instead
        }
        const auto key = std::make_tuple(pi, ni, material);
        auto [it, inserted] = vertex_of.try_emplace(key, static_cast<uint32_t>(mesh.positions.size()));
        if (inserted) {
          if (static_cast<int>(mesh.positions.size()) >= limits.max_vertices) {
            return TooMany(where, "vertices", limits.max_vertices, "max_vertices");
          }
          mesh.positions.push_back(v[pi]);
          mesh.normals.push_back(ni >= 0 ? vn[ni] : Eigen::Vector3f::Zero());
          normal_missing.push_back(ni < 0);
          mesh.colors.push_back(material >= 0 ? materials[material_names[material]] : v_color[pi]);
        }
        polygon.push_back(it->second);
      }
      if (mesh.TriangleCount() + polygon.size() - 2 > static_cast<size_t>(limits.max_triangles)) {
        return TooMany(where, "triangles", limits.max_triangles, "max_triangles");
      }
      for (size_t k = 1; k + 1 < polygon.size(); ++k) {
        mesh.indices.insert(mesh.indices.end(), {polygon[0], polygon[k], polygon[k + 1]});
      }
    }
  }
  if (mesh.indices.empty()) return absl::InvalidArgumentError("obj: no faces");
  ComputeNormals(&mesh, normal_missing);
  MARRT_RETURN_IF_ERROR(ValidateMesh(mesh, limits));
  return mesh;
}

namespace {

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool PlyTypeFromName(absl::string_view name, PlyType* type) {
  static const std::map<absl::string_view, PlyType> kTypes = {
      {"char", PlyType::kInt8},     {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},   {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16}, {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},   {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32}, {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
      {"float64", PlyType::kFloat64}};
  const auto it = kTypes.find(name);
  if (it == kTypes.end()) return false;
  *type = it->second;
  return true;
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;
};

struct PlyElement {
  std::string name;
  int64_t count = 0;
  std::vector<PlyProperty> properties;
};

// Reads the body, value by value, ascii tokens or little-endian binary.
class PlyReader {
 public:
  PlyReader(absl::string_view body, bool binary) : body_(body), binary_(binary) {}

  bool Next(PlyType type, double* out) {
    if (!binary_) {
      while (pos_ < body_.size() && absl::ascii_isspace(static_cast<unsigned char>(body_[pos_]))) ++pos_;
      const size_t start = pos_;
      while (pos_ < body_.size() && !absl::ascii_isspace(static_cast<unsigned char>(body_[pos_]))) ++pos_;
      if (start == pos_) return false;
      return absl::SimpleAtod(body_.substr(start, pos_ - start), out);
    }
    switch (type) {
      case PlyType::kInt8: return Binary<int8_t>(out);
      case PlyType::kUint8: return Binary<uint8_t>(out);
      case PlyType::kInt16: return Binary<int16_t>(out);
      case PlyType::kUint16: return Binary<uint16_t>(out);
      case PlyType::kInt32: return Binary<int32_t>(out);
      case PlyType::kUint32: return Binary<uint32_t>(out);
      case PlyType::kFloat32: return Binary<float>(out);
      case PlyType::kFloat64: return Binary<double>(out);
    }
    return false;
  }

 private:
  // The host is little-endian (x86-64, AArch64), as the format here is.
  template <typename T>
  bool Binary(double* out) {
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "binary PLY reading assumes a little-endian host");
    if (body_.size() - pos_ < sizeof(T)) return false;
    T value;
    std::memcpy(&value, body_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    *out = static_cast<double>(value);
    return true;
  }

  absl::string_view body_;
  bool binary_;
  size_t pos_ = 0;
};

}  // namespace

absl::StatusOr<Mesh> ParsePly(absl::string_view bytes, const MeshLimits& limits) {
  MARRT_RETURN_IF_ERROR(PrefixField(limits.Check(), "limits"));
  // Header: text lines up to "end_header".
  size_t pos = 0;
  int line_no = 0;
  bool binary = false, have_format = false, ended = false;
  std::vector<PlyElement> elements;
  while (pos < bytes.size() && !ended) {
    size_t eol = bytes.find('\n', pos);
    if (eol == absl::string_view::npos) eol = bytes.size();
    const absl::string_view line = absl::StripAsciiWhitespace(bytes.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    const std::string where = absl::StrCat("ply header line ", line_no);
    const std::vector<absl::string_view> t = Tokens(line);
    if (line_no == 1) {
      if (line != "ply") return absl::InvalidArgumentError("ply: does not start with the line 'ply'");
      continue;
    }
    if (t.empty() || t[0] == "comment" || t[0] == "obj_info") continue;
    if (t[0] == "format") {
      if (t.size() < 2) return absl::InvalidArgumentError(absl::StrCat(where, ": format without a kind"));
      if (t[1] == "ascii") {
        binary = false;
      } else if (t[1] == "binary_little_endian") {
        binary = true;
      } else {
        return absl::UnimplementedError(
            absl::StrCat(where, ": format '", t[1], "' is not supported (ascii, binary_little_endian)"));
      }
      have_format = true;
    } else if (t[0] == "element") {
      int64_t count = 0;
      if (t.size() != 3 || !absl::SimpleAtoi(t[2], &count) || count < 0) {
        return absl::InvalidArgumentError(absl::StrCat(where, ": expected 'element <name> <count>'"));
      }
      elements.push_back({std::string(t[1]), count, {}});
    } else if (t[0] == "property") {
      if (elements.empty()) return absl::InvalidArgumentError(absl::StrCat(where, ": property before any element"));
      PlyProperty p;
      if (t.size() == 5 && t[1] == "list") {
        p.is_list = true;
        if (!PlyTypeFromName(t[2], &p.count_type) || !PlyTypeFromName(t[3], &p.type)) {
          return absl::InvalidArgumentError(absl::StrCat(where, ": unknown list types '", t[2], " ", t[3], "'"));
        }
        p.name = std::string(t[4]);
      } else if (t.size() == 3) {
        if (!PlyTypeFromName(t[1], &p.type)) return absl::InvalidArgumentError(absl::StrCat(where, ": unknown type '", t[1], "'"));
        p.name = std::string(t[2]);
      } else {
        return absl::InvalidArgumentError(absl::StrCat(where, ": expected 'property <type> <name>' or 'property list ...'"));
      }
      elements.back().properties.push_back(p);
    } else if (t[0] == "end_header") {
      ended = true;
    } else {
      return absl::InvalidArgumentError(absl::StrCat(where, ": unknown keyword '", t[0], "'"));
    }
  }
  if (!ended) return absl::InvalidArgumentError("ply: no end_header");
  if (!have_format) return absl::InvalidArgumentError("ply: no format line");

  const PlyElement* vertex_el = nullptr;
  const PlyElement* face_el = nullptr;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") vertex_el = &e;
    if (e.name == "face") face_el = &e;
  }
  if (vertex_el == nullptr || face_el == nullptr) return absl::InvalidArgumentError("ply: needs element vertex and element face");
  if (vertex_el->count > limits.max_vertices) {
    return absl::InvalidArgumentError(absl::StrCat("ply header: ", vertex_el->count, " vertices, above limits.max_vertices ",
                                                   limits.max_vertices));
  }
  if (face_el->count > limits.max_triangles) {
    return absl::InvalidArgumentError(absl::StrCat("ply header: ", face_el->count, " faces, above limits.max_triangles ",
                                                   limits.max_triangles));
  }
  auto find = [](const PlyElement& e, std::initializer_list<const char*> names) {
    for (size_t i = 0; i < e.properties.size(); ++i) {
      for (const char* n : names) {
        if (e.properties[i].name == n && !e.properties[i].is_list) return static_cast<int>(i);
      }
    }
    return -1;
  };
  const int px = find(*vertex_el, {"x"}), py = find(*vertex_el, {"y"}), pz = find(*vertex_el, {"z"});
  if (px < 0 || py < 0 || pz < 0) return absl::InvalidArgumentError("ply: element vertex needs properties x, y, z");
  const int nx = find(*vertex_el, {"nx"}), ny = find(*vertex_el, {"ny"}), nz = find(*vertex_el, {"nz"});
  const int cr = find(*vertex_el, {"red", "r"}), cg = find(*vertex_el, {"green", "g"}), cb = find(*vertex_el, {"blue", "b"});
  const bool has_normals = nx >= 0 && ny >= 0 && nz >= 0, has_colors = cr >= 0 && cg >= 0 && cb >= 0;
  int face_list = -1;
  for (size_t i = 0; i < face_el->properties.size(); ++i) {
    const PlyProperty& p = face_el->properties[i];
    if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) face_list = static_cast<int>(i);
  }
  if (face_list < 0) return absl::InvalidArgumentError("ply: element face needs a list property vertex_indices");

  Mesh mesh;
  mesh.positions.reserve(vertex_el->count);
  PlyReader reader(bytes.substr(std::min(pos, bytes.size())), binary);
  std::vector<double> values;
  std::vector<uint32_t> polygon;
  for (const PlyElement& e : elements) {
    for (int64_t i = 0; i < e.count; ++i) {
      const std::string where = absl::StrCat("ply: data ends in element '", e.name, "' ", i, " of ", e.count);
      values.assign(e.properties.size(), 0.0);
      polygon.clear();
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (!p.is_list) {
          if (!reader.Next(p.type, &values[k])) return absl::InvalidArgumentError(where);
          continue;
        }
        double count = 0;
        if (!reader.Next(p.count_type, &count)) return absl::InvalidArgumentError(where);
        if (!(count >= 0 && count <= 1024)) {
          return absl::InvalidArgumentError(absl::StrCat("ply: element '", e.name, "' ", i, " has a list of ", count,
                                                         " items (0..1024 accepted)"));
        }
        const bool indices = &e == face_el && static_cast<int>(k) == face_list;
        for (int j = 0; j < static_cast<int>(count); ++j) {
          double item = 0;
          if (!reader.Next(p.type, &item)) return absl::InvalidArgumentError(where);
          if (!indices) continue;
          if (!(item >= 0 && item < static_cast<double>(vertex_el->count)) || item != std::floor(item)) {
            return absl::InvalidArgumentError(absl::StrCat("ply: face ", i, " index ", item, " out of range (",
                                                           vertex_el->count, " vertices)"));
          }
          polygon.push_back(static_cast<uint32_t>(item));
        }
      }
      if (&e == vertex_el) {
        const Eigen::Vector3f p(values[px], values[py], values[pz]);
        if (!p.allFinite()) return absl::InvalidArgumentError(absl::StrCat("ply: vertex ", i, " is not finite"));
        mesh.positions.push_back(p);
        Eigen::Vector3f n = Eigen::Vector3f::Zero();
        if (has_normals) n = Eigen::Vector3f(values[nx], values[ny], values[nz]);
        mesh.normals.push_back(n.allFinite() && n.norm() > 0.0f ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::Zero());
        Eigen::Vector3f c = kDefaultColor;
        if (has_colors) {
          const float scale = vertex_el->properties[cr].type == PlyType::kUint8 ? 1.0f / 255.0f : 1.0f;
          c = (Eigen::Vector3f(values[cr], values[cg], values[cb]) * scale).cwiseMax(0.0f).cwiseMin(1.0f);
        }
        mesh.colors.push_back(c);
      } else if (&e == face_el) {
        if (polygon.size() < 3) {
          return absl::InvalidArgumentError(absl::StrCat("ply: face ", i, " has ", polygon.size(), " vertices (at least 3)"));
        }
        if (mesh.TriangleCount() + polygon.size() - 2 > static_cast<size_t>(limits.max_triangles)) {
          return TooMany(absl::StrCat("ply: face ", i), "triangles", limits.max_triangles, "max_triangles");
        }
        for (size_t k = 1; k + 1 < polygon.size(); ++k) {
          mesh.indices.insert(mesh.indices.end(), {polygon[0], polygon[k], polygon[k + 1]});
        }
      }
    }
  }
  std::vector<bool> missing(mesh.positions.size());
  for (size_t i = 0; i < missing.size(); ++i) missing[i] = mesh.normals[i].isZero();
  ComputeNormals(&mesh, missing);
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
  AddBox(&mesh, Eigen::Vector3f::Constant(-h), Eigen::Vector3f::Constant(h), faces);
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
