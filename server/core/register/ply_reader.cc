#include "server/core/register/ply_reader.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "server/core/util/status_macros.h"

namespace marrt {
namespace {

std::vector<absl::string_view> Tokens(absl::string_view line) {
  return absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
}

enum class PlyType { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool PlyTypeFromName(absl::string_view name, PlyType* type) {
  static const std::map<absl::string_view, PlyType> kTypes = {
      {"char", PlyType::kInt8},      {"int8", PlyType::kInt8},       {"uchar", PlyType::kUint8},
      {"uint8", PlyType::kUint8},    {"short", PlyType::kInt16},     {"int16", PlyType::kInt16},
      {"ushort", PlyType::kUint16},  {"uint16", PlyType::kUint16},   {"int", PlyType::kInt32},
      {"int32", PlyType::kInt32},    {"uint", PlyType::kUint32},     {"uint32", PlyType::kUint32},
      {"float", PlyType::kFloat32},  {"float32", PlyType::kFloat32}, {"double", PlyType::kFloat64},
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

struct PlyHeader {
  bool binary = false;
  std::vector<PlyElement> elements;
  size_t body_start = 0;  // offset of the first byte after the end_header line
};

// Where the mesh lies in the header's elements (the last element of each name counts).
struct PlyLayout {
  const PlyElement* vertex = nullptr;
  const PlyElement* face = nullptr;
  int x = -1, y = -1, z = -1;  // property columns of the vertex element
  int nx = -1, ny = -1, nz = -1;
  int red = -1, green = -1, blue = -1;
  bool has_normals = false, has_colors = false;
  int face_list = -1;  // property column of the face's index list
};

// Reads the body, value by value, ascii tokens or little-endian binary.
class PlyBodyReader {
 public:
  PlyBodyReader(absl::string_view body, bool binary) : body_(body), binary_(binary) {}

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

// `property <type> <name>` or `property list <count type> <item type> <name>`.
absl::StatusOr<PlyProperty> ParsePlyProperty(const std::vector<absl::string_view>& t, const std::string& where) {
  PlyProperty p;
  if (t.size() == 5 && t[1] == "list") {
    p.is_list = true;
    if (!PlyTypeFromName(t[2], &p.count_type) || !PlyTypeFromName(t[3], &p.type)) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": unknown list types '", t[2], " ", t[3], "'"));
    }
    p.name = std::string(t[4]);
  } else if (t.size() == 3) {
    if (!PlyTypeFromName(t[1], &p.type)) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": unknown type '", t[1], "'"));
    }
    p.name = std::string(t[2]);
  } else {
    return absl::InvalidArgumentError(
        absl::StrCat(where, ": expected 'property <type> <name>' or 'property list ...'"));
  }
  return p;
}

// One header line after the first, as tokens `t`: format, element, property, comment, obj_info
// or end_header (which sets `*ended`).
absl::Status ParsePlyHeaderLine(const std::vector<absl::string_view>& t, const std::string& where, PlyHeader* header,
                                bool* have_format, bool* ended) {
  if (t.empty() || t[0] == "comment" || t[0] == "obj_info") return absl::OkStatus();
  if (t[0] == "format") {
    if (t.size() < 2) return absl::InvalidArgumentError(absl::StrCat(where, ": format without a kind"));
    if (t[1] == "ascii") {
      header->binary = false;
    } else if (t[1] == "binary_little_endian") {
      header->binary = true;
    } else {
      return absl::UnimplementedError(
          absl::StrCat(where, ": format '", t[1], "' is not supported (ascii, binary_little_endian)"));
    }
    *have_format = true;
  } else if (t[0] == "element") {
    int64_t count = 0;
    if (t.size() != 3 || !absl::SimpleAtoi(t[2], &count) || count < 0) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": expected 'element <name> <count>'"));
    }
    header->elements.push_back({std::string(t[1]), count, {}});
  } else if (t[0] == "property") {
    if (header->elements.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(where, ": property before any element"));
    }
    MARRT_ASSIGN_OR_RETURN(PlyProperty p, ParsePlyProperty(t, where));
    header->elements.back().properties.push_back(std::move(p));
  } else if (t[0] == "end_header") {
    *ended = true;
  } else {
    return absl::InvalidArgumentError(absl::StrCat(where, ": unknown keyword '", t[0], "'"));
  }
  return absl::OkStatus();
}

// Header: text lines from "ply" up to "end_header".
absl::StatusOr<PlyHeader> ParsePlyHeader(absl::string_view bytes) {
  PlyHeader header;
  size_t pos = 0;
  int line_no = 0;
  bool have_format = false, ended = false;
  while (pos < bytes.size() && !ended) {
    size_t eol = bytes.find('\n', pos);
    if (eol == absl::string_view::npos) eol = bytes.size();
    const absl::string_view line = absl::StripAsciiWhitespace(bytes.substr(pos, eol - pos));
    pos = eol + 1;
    ++line_no;
    if (line_no == 1) {
      if (line != "ply") return absl::InvalidArgumentError("ply: does not start with the line 'ply'");
      continue;
    }
    MARRT_RETURN_IF_ERROR(
        ParsePlyHeaderLine(Tokens(line), absl::StrCat("ply header line ", line_no), &header, &have_format, &ended));
  }
  if (!ended) return absl::InvalidArgumentError("ply: no end_header");
  if (!have_format) return absl::InvalidArgumentError("ply: no format line");
  header.body_start = std::min(pos, bytes.size());
  return header;
}

// The header's counts against `limits`, before anything is allocated or read for them. Elements
// other than the mesh's are read and skipped row by row; a row may hold no bytes at all, so
// their counts are held to the larger of the two limits too.
absl::Status CheckPlyCounts(const PlyHeader& header, const PlyElement& vertex, const PlyElement& face,
                            const MeshLimits& limits) {
  if (vertex.count > limits.max_vertices) {
    return absl::InvalidArgumentError(
        absl::StrCat("ply header: ", vertex.count, " vertices, above limits.max_vertices ", limits.max_vertices));
  }
  if (face.count > limits.max_triangles) {
    return absl::InvalidArgumentError(
        absl::StrCat("ply header: ", face.count, " faces, above limits.max_triangles ", limits.max_triangles));
  }
  const int64_t max_rows = std::max<int64_t>(limits.max_vertices, limits.max_triangles);
  for (const PlyElement& e : header.elements) {
    if (e.count > max_rows) {
      return absl::InvalidArgumentError(absl::StrCat("ply header: element '", e.name, "' has ", e.count,
                                                     " rows, above limits.max_vertices and limits.max_triangles"));
    }
  }
  return absl::OkStatus();
}

// The column of the first scalar property of `e` named one of `names`, or -1.
int FindPlyProperty(const PlyElement& e, std::initializer_list<const char*> names) {
  for (size_t i = 0; i < e.properties.size(); ++i) {
    for (const char* n : names) {
      if (e.properties[i].name == n && !e.properties[i].is_list) return static_cast<int>(i);
    }
  }
  return -1;
}

// The vertex and face elements, their counts held against `limits`, and the property columns
// the mesh is read from.
absl::StatusOr<PlyLayout> FindPlyLayout(const PlyHeader& header, const MeshLimits& limits) {
  PlyLayout layout;
  for (const PlyElement& e : header.elements) {
    if (e.name == "vertex") layout.vertex = &e;
    if (e.name == "face") layout.face = &e;
  }
  if (layout.vertex == nullptr || layout.face == nullptr) {
    return absl::InvalidArgumentError("ply: needs element vertex and element face");
  }
  MARRT_RETURN_IF_ERROR(CheckPlyCounts(header, *layout.vertex, *layout.face, limits));
  const PlyElement& v = *layout.vertex;
  layout.x = FindPlyProperty(v, {"x"});
  layout.y = FindPlyProperty(v, {"y"});
  layout.z = FindPlyProperty(v, {"z"});
  if (layout.x < 0 || layout.y < 0 || layout.z < 0) {
    return absl::InvalidArgumentError("ply: element vertex needs properties x, y, z");
  }
  layout.nx = FindPlyProperty(v, {"nx"});
  layout.ny = FindPlyProperty(v, {"ny"});
  layout.nz = FindPlyProperty(v, {"nz"});
  layout.red = FindPlyProperty(v, {"red", "r"});
  layout.green = FindPlyProperty(v, {"green", "g"});
  layout.blue = FindPlyProperty(v, {"blue", "b"});
  layout.has_normals = layout.nx >= 0 && layout.ny >= 0 && layout.nz >= 0;
  layout.has_colors = layout.red >= 0 && layout.green >= 0 && layout.blue >= 0;
  for (size_t i = 0; i < layout.face->properties.size(); ++i) {
    const PlyProperty& p = layout.face->properties[i];
    if (p.is_list && (p.name == "vertex_indices" || p.name == "vertex_index")) layout.face_list = static_cast<int>(i);
  }
  if (layout.face_list < 0) return absl::InvalidArgumentError("ply: element face needs a list property vertex_indices");
  return layout;
}

// Element `i` of `e`: each scalar property into `values` (0 for a list), and the items of the
// list in column `index_list` (-1: none) into `polygon` as vertex indices below `vertex_count`.
absl::Status ReadPlyElement(const PlyElement& e, int64_t i, int index_list, int64_t vertex_count, PlyBodyReader* reader,
                            std::vector<double>* values, std::vector<uint32_t>* polygon) {
  auto data_ends = [&] {
    return absl::InvalidArgumentError(absl::StrCat("ply: data ends in element '", e.name, "' ", i, " of ", e.count));
  };
  values->assign(e.properties.size(), 0.0);
  polygon->clear();
  for (size_t k = 0; k < e.properties.size(); ++k) {
    const PlyProperty& p = e.properties[k];
    if (!p.is_list) {
      if (!reader->Next(p.type, &(*values)[k])) return data_ends();
      continue;
    }
    double count = 0;
    if (!reader->Next(p.count_type, &count)) return data_ends();
    if (!(count >= 0 && count <= 1024)) {
      return absl::InvalidArgumentError(
          absl::StrCat("ply: element '", e.name, "' ", i, " has a list of ", count, " items (0..1024 accepted)"));
    }
    const bool indices = static_cast<int>(k) == index_list;
    for (int j = 0; j < static_cast<int>(count); ++j) {
      double item = 0;
      if (!reader->Next(p.type, &item)) return data_ends();
      if (!indices) continue;
      if (!(item >= 0 && item < static_cast<double>(vertex_count)) || item != std::floor(item)) {
        return absl::InvalidArgumentError(
            absl::StrCat("ply: face ", i, " index ", item, " out of range (", vertex_count, " vertices)"));
      }
      polygon->push_back(static_cast<uint32_t>(item));
    }
  }
  return absl::OkStatus();
}

// Vertex `i` from its property `values`: position, unit normal (zero: none given) and colour.
absl::Status AppendPlyVertex(const std::vector<double>& values, const PlyLayout& layout, int64_t i, Mesh* mesh) {
  const Eigen::Vector3f p(values[layout.x], values[layout.y], values[layout.z]);
  if (!p.allFinite()) return absl::InvalidArgumentError(absl::StrCat("ply: vertex ", i, " is not finite"));
  mesh->positions.push_back(p);
  Eigen::Vector3f n = Eigen::Vector3f::Zero();
  if (layout.has_normals) n = Eigen::Vector3f(values[layout.nx], values[layout.ny], values[layout.nz]);
  mesh->normals.push_back(n.allFinite() && n.norm() > 0.0f ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::Zero());
  Eigen::Vector3f c = kDefaultMeshColor;
  if (layout.has_colors) {
    const float scale = layout.vertex->properties[layout.red].type == PlyType::kUint8 ? 1.0f / 255.0f : 1.0f;
    c = (Eigen::Vector3f(values[layout.red], values[layout.green], values[layout.blue]) * scale)
            .cwiseMax(0.0f)
            .cwiseMin(1.0f);
  }
  mesh->colors.push_back(c);
  return absl::OkStatus();
}

// Face `i`, fanned into triangles.
absl::Status AppendPlyFace(const std::vector<uint32_t>& polygon, int64_t i, const MeshLimits& limits, Mesh* mesh) {
  if (polygon.size() < 3) {
    return absl::InvalidArgumentError(absl::StrCat("ply: face ", i, " has ", polygon.size(), " vertices (at least 3)"));
  }
  if (mesh->TriangleCount() + polygon.size() - 2 > static_cast<size_t>(limits.max_triangles)) {
    return MeshLimitError(absl::StrCat("ply: face ", i), "triangles", limits.max_triangles, "max_triangles");
  }
  for (size_t k = 1; k + 1 < polygon.size(); ++k) {
    mesh->indices.insert(mesh->indices.end(), {polygon[0], polygon[k], polygon[k + 1]});
  }
  return absl::OkStatus();
}

// Every element of the body in header order; the vertex and face elements become the mesh.
absl::StatusOr<Mesh> ReadPlyBody(absl::string_view body, const PlyHeader& header, const PlyLayout& layout,
                                 const MeshLimits& limits) {
  Mesh mesh;
  mesh.positions.reserve(layout.vertex->count);
  PlyBodyReader reader(body, header.binary);
  std::vector<double> values;
  std::vector<uint32_t> polygon;
  for (const PlyElement& e : header.elements) {
    const int index_list = &e == layout.face ? layout.face_list : -1;
    for (int64_t i = 0; i < e.count; ++i) {
      MARRT_RETURN_IF_ERROR(ReadPlyElement(e, i, index_list, layout.vertex->count, &reader, &values, &polygon));
      if (&e == layout.vertex) {
        MARRT_RETURN_IF_ERROR(AppendPlyVertex(values, layout, i, &mesh));
      } else if (&e == layout.face) {
        MARRT_RETURN_IF_ERROR(AppendPlyFace(polygon, i, limits, &mesh));
      }
    }
  }
  return mesh;
}

}  // namespace

absl::StatusOr<Mesh> ReadPly(absl::string_view bytes, const MeshLimits& limits) {
  MARRT_ASSIGN_OR_RETURN(const PlyHeader header, ParsePlyHeader(bytes));
  MARRT_ASSIGN_OR_RETURN(const PlyLayout layout, FindPlyLayout(header, limits));
  MARRT_ASSIGN_OR_RETURN(Mesh mesh, ReadPlyBody(bytes.substr(header.body_start), header, layout, limits));
  std::vector<bool> missing(mesh.positions.size());
  for (size_t i = 0; i < missing.size(); ++i) missing[i] = mesh.normals[i].isZero();
  ComputeNormals(&mesh, missing);
  return mesh;
}

}  // namespace marrt
