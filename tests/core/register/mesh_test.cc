// Meshes for the Inserter: OBJ (+ MTL) and PLY (ascii, binary little-endian) parsing with errors
// that say where, the limits, and the built-in primitives.
#include "server/core/register/mesh.h"

#include <Eigen/Geometry>

#include <cstring>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "server/core/util/field_error.h"

namespace marrt {
namespace {

using ::testing::HasSubstr;

TEST(ObjTest, QuadIsFannedAndGetsComputedNormals) {
  const auto mesh = ParseObj(
      "# a unit square\n"
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
      "f 1 2 3 4\n");
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->positions.size(), 4u);
  EXPECT_EQ(mesh->indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3}));
  for (const Eigen::Vector3f& n : mesh->normals) EXPECT_LT((n - Eigen::Vector3f::UnitZ()).norm(), 1e-6);
  for (const Eigen::Vector3f& c : mesh->colors) EXPECT_LT((c - Eigen::Vector3f::Constant(0.8f)).norm(), 1e-6);
}

TEST(ObjTest, CornerFormsNegativeIndicesAndMaterials) {
  const std::string obj =
      "mtllib m.mtl\n"
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
      "vt 0 0\nvt 1 0\nvt 0 1\n"
      "vn 0 0 2\n"
      "usemtl red\n"
      "f 1/1/1 2/2/1 3/3/1\n"
      "usemtl blue\n"
      "f -4//1 -3//1 -1//1\n"  // 1 2 4 with the same normal
      "f 1/1 3/3 4/2\n";       // v/vt: normals computed
  const std::string mtl = "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n";
  const auto mesh = ParseObj(obj, mtl);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  ASSERT_EQ(mesh->TriangleCount(), 3u);
  // Vertices are split where the colour differs: 3 red + 3 blue + 3 blue without normals.
  EXPECT_EQ(mesh->positions.size(), 9u);
  EXPECT_EQ(mesh->colors[mesh->indices[0]], Eigen::Vector3f(1, 0, 0));
  EXPECT_EQ(mesh->colors[mesh->indices[3]], Eigen::Vector3f(0, 0, 1));
  EXPECT_EQ(mesh->positions[mesh->indices[5]], Eigen::Vector3f(0, 0, 1));
  EXPECT_LT((mesh->normals[mesh->indices[0]] - Eigen::Vector3f::UnitZ()).norm(), 1e-6);  // given, normalised
  // Face 1 3 4 lies in the plane x = 0: its computed normal is +-x.
  EXPECT_NEAR(std::abs(mesh->normals[mesh->indices[6]].x()), 1.0f, 1e-6);
}

TEST(ObjTest, VertexColoursAreUsedWithoutMaterials) {
  const auto mesh = ParseObj("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->colors[1], Eigen::Vector3f(0, 1, 0));
}

TEST(ObjTest, ErrorsNameTheLine) {
  std::string obj;
  for (int i = 0; i < 30; ++i) obj += "v 0 0 " + std::to_string(i) + "\n";
  const auto out_of_range = ParseObj(obj + "\n f 1 2 40\n");
  EXPECT_EQ(out_of_range.status().message(), "obj line 32: face index 40 out of range (30 vertices)");
  EXPECT_EQ(ParseObj(obj + "f 1 2 -31\n").status().message(), "obj line 31: face index -31 out of range (30 vertices)");
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").status().message()),
              HasSubstr("obj line 4: face index 0"));
  EXPECT_THAT(std::string(ParseObj("v 0 0\n").status().message()), HasSubstr("obj line 1: v needs three"));
  EXPECT_THAT(std::string(ParseObj("v 0 0 nan\n").status().message()), HasSubstr("obj line 1"));
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\nv 1 0 0\nf 1 2\n").status().message()),
              HasSubstr("obj line 3: a face needs at least 3"));
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1/1/1 2 3\n").status().message()),
              HasSubstr("obj line 4: face corner '1/1/1/1'"));
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1//2 2 3\n").status().message()),
              HasSubstr("obj line 4: normal index 2 out of range (0 normals)"));
  EXPECT_THAT(
      std::string(
          ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl x\nf 1 2 3\n", "newmtl y\nKd 1 1 1\n").status().message()),
      HasSubstr("obj line 4: usemtl 'x' is not in the MTL text"));
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\n", "Kd 1 1 1\n").status().message()),
              HasSubstr("mtl line 1: Kd before newmtl"));
  EXPECT_EQ(ParseObj("v 0 0 0\n").status().message(), "obj: no faces");
}

TEST(ObjTest, LimitsRefuseLargeMeshes) {
  MeshLimits limits;
  limits.max_vertices = 3;
  const auto mesh = ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n", {}, limits);
  EXPECT_EQ(mesh.status().message(), "obj line 4: more than 3 vertices (limits.max_vertices)");
  limits.max_vertices = 10;
  limits.max_triangles = 1;
  EXPECT_THAT(std::string(ParseObj("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3 4\n", {}, limits).status().message()),
              HasSubstr("more than 1 triangles (limits.max_triangles)"));
  limits.max_vertices = 0;
  EXPECT_EQ(ErrorField(ParseObj("", {}, limits).status()), "limits.max_vertices");
}

constexpr char kAsciiPly[] =
    "ply\n"
    "format ascii 1.0\n"
    "comment a coloured quad and a triangle\n"
    "element vertex 5\n"
    "property float x\nproperty float y\nproperty float z\n"
    "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    "element face 2\n"
    "property list uchar int vertex_indices\n"
    "end_header\n"
    "0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 255 255 255\n0 0 1 0 0 0\n"
    "4 0 1 2 3\n"
    "3 0 1 4\n";

TEST(PlyTest, AsciiWithColoursAndPolygons) {
  const auto mesh = ParsePly(kAsciiPly);
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->positions.size(), 5u);
  EXPECT_EQ(mesh->indices, (std::vector<uint32_t>{0, 1, 2, 0, 2, 3, 0, 1, 4}));
  EXPECT_EQ(mesh->colors[1], Eigen::Vector3f(0, 1, 0));
  EXPECT_EQ(mesh->colors[3], Eigen::Vector3f(1, 1, 1));
  EXPECT_LT((mesh->normals[2] - Eigen::Vector3f::UnitZ()).norm(), 1e-6);  // only on the quad
}

// A binary little-endian PLY: vertex x y z nx ny nz (float), an extra element skipped, faces
// with int counts and uint indices.
std::string BinaryPly() {
  std::string s =
      "ply\nformat binary_little_endian 1.0\n"
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "element edge 1\nproperty int vertex1\nproperty int vertex2\n"
      "element face 1\nproperty list int uint vertex_indices\nproperty uchar flags\n"
      "end_header\n";
  auto put = [&s](const auto& value) { s.append(reinterpret_cast<const char*>(&value), sizeof(value)); };
  const float v[3][6] = {{0, 0, 0, 0, 0, -1}, {2, 0, 0, 0, 0, -1}, {0, 2, 0, 0, 0, -1}};
  for (const auto& row : v) {
    for (float f : row) put(f);
  }
  put(int32_t{0});
  put(int32_t{1});
  put(int32_t{3});
  for (uint32_t i : {0u, 1u, 2u}) put(i);
  put(uint8_t{7});
  return s;
}

TEST(PlyTest, BinaryLittleEndianWithNormalsAndOtherElements) {
  const auto mesh = ParsePly(BinaryPly());
  ASSERT_TRUE(mesh.ok()) << mesh.status();
  EXPECT_EQ(mesh->positions[1], Eigen::Vector3f(2, 0, 0));
  EXPECT_EQ(mesh->normals[0], Eigen::Vector3f(0, 0, -1));  // given, not computed (+z)
  EXPECT_EQ(mesh->indices, (std::vector<uint32_t>{0, 1, 2}));
}

TEST(PlyTest, TruncationAndMalformedHeadersAreNamed) {
  const std::string full = BinaryPly();
  EXPECT_EQ(ParsePly(full.substr(0, full.size() - 6)).status().message(), "ply: data ends in element 'face' 0 of 1");
  const std::string ascii = kAsciiPly;
  EXPECT_EQ(ParsePly(ascii.substr(0, ascii.find("1 1 0 0 0 255"))).status().message(),
            "ply: data ends in element 'vertex' 2 of 5");
  EXPECT_THAT(std::string(ParsePly("ply\nformat binary_big_endian 1.0\nend_header\n").status().message()),
              HasSubstr("ply header line 2: format 'binary_big_endian' is not supported"));
  EXPECT_EQ(ParsePly("ply\nformat ascii 1.0\nelement vertex 1\n").status().message(), "ply: no end_header");
  EXPECT_THAT(std::string(ParsePly("ply\nformat ascii 1.0\nproperty float x\nend_header\n").status().message()),
              HasSubstr("ply header line 3: property before any element"));
  EXPECT_THAT(
      std::string(
          ParsePly("ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\nend_header\n").status().message()),
      HasSubstr("ply header line 4: unknown type 'half'"));
  EXPECT_EQ(ParsePly("obj\n").status().message(), "ply: does not start with the line 'ply'");
  std::string bad_index = ascii;
  bad_index.replace(bad_index.find("3 0 1 4"), 7, "3 0 1 9");
  EXPECT_EQ(ParsePly(bad_index).status().message(), "ply: face 1 index 9 out of range (5 vertices)");
}

TEST(PlyTest, LimitsAreCheckedOnTheHeaderCounts) {
  MeshLimits limits;
  limits.max_vertices = 4;
  EXPECT_EQ(ParsePly(kAsciiPly, limits).status().message(), "ply header: 5 vertices, above limits.max_vertices 4");
}

// An element of no properties costs no bytes a row: its count alone must not make the reader
// loop (a header naming 10^18 of them is refused at once), nor may a repeated element name hide
// an earlier count.
TEST(PlyTest, EveryElementCountIsHeldToTheLimits) {
  const std::string empty_rows =
      "ply\nformat ascii 1.0\nelement junk 1000000000000000000\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_EQ(ParsePly(empty_rows, MeshLimits()).status().message(),
            "ply header: element 'junk' has 1000000000000000000 rows, above limits.max_vertices and "
            "limits.max_triangles");
  const std::string repeated =
      "ply\nformat ascii 1.0\nelement vertex 1000000000000\nelement vertex 3\nproperty float x\n"
      "property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
      "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  EXPECT_THAT(std::string(ParsePly(repeated, MeshLimits()).status().message()), HasSubstr("element 'vertex' has"));
}

// Every triangle of a closed primitive winds counter-clockwise seen from outside, and agrees
// with its vertices' normals.
void ExpectOutwardTriangles(const Mesh& mesh, const Eigen::Vector3f& centre) {
  for (size_t t = 0; t < mesh.indices.size(); t += 3) {
    const Eigen::Vector3f& a = mesh.positions[mesh.indices[t]];
    const Eigen::Vector3f& b = mesh.positions[mesh.indices[t + 1]];
    const Eigen::Vector3f& c = mesh.positions[mesh.indices[t + 2]];
    const Eigen::Vector3f n = (b - a).cross(c - a).normalized();
    EXPECT_GT(n.dot(mesh.normals[mesh.indices[t]]), 0.999f) << "triangle " << t / 3;
    EXPECT_GT(n.dot((a + b + c) / 3.0f - centre), 0.0f) << "triangle " << t / 3;
  }
}

TEST(PrimitivesTest, CubeAxesAndGridAreValidAndOutward) {
  const Mesh cube = MakeCube(2.0);
  ASSERT_TRUE(ValidateMesh(cube).ok());
  EXPECT_EQ(cube.positions.size(), 24u);
  EXPECT_EQ(cube.TriangleCount(), 12u);
  // It stands on z = 0, centred over the origin: its base on the anchor's surface.
  for (const Eigen::Vector3f& p : cube.positions) {
    EXPECT_EQ(p.head<2>().cwiseAbs(), Eigen::Vector2f::Ones());
    EXPECT_TRUE(p.z() == 0.0f || p.z() == 2.0f) << p.z();
  }
  ExpectOutwardTriangles(cube, Eigen::Vector3f(0.0f, 0.0f, 1.0f));

  const Mesh axes = MakeAxes(1.0);
  ASSERT_TRUE(ValidateMesh(axes).ok());
  EXPECT_EQ(axes.TriangleCount(), 36u);
  for (size_t i = 0; i < axes.positions.size(); ++i) {
    const int axis = axes.colors[i].x() > 0 ? 0 : axes.colors[i].y() > 0 ? 1 : 2;
    EXPECT_GE(axes.positions[i][axis], 0.0f);
    EXPECT_LE(axes.positions[i][axis], 1.0f);
    EXPECT_LE(axes.positions[i][(axis + 1) % 3], 0.02f + 1e-6f);
  }
  for (int a = 0; a < 3; ++a) {
    Mesh one;
    for (size_t t = 0; t < axes.indices.size(); ++t) {
      if (t / 36 != static_cast<size_t>(a)) continue;
      one.indices.push_back(static_cast<uint32_t>(one.positions.size()));
      one.positions.push_back(axes.positions[axes.indices[t]]);
      one.normals.push_back(axes.normals[axes.indices[t]]);
    }
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();
    centre[a] = 0.5f;
    ExpectOutwardTriangles(one, centre);
  }

  const Mesh grid = MakeGrid(4.0, 4);
  ASSERT_TRUE(ValidateMesh(grid).ok());
  EXPECT_EQ(grid.TriangleCount(), 2u * 2u * 5u);
  for (const Eigen::Vector3f& p : grid.positions) EXPECT_EQ(p.z(), 0.0f);
}

TEST(ValidateMeshTest, ErrorsNameTheField) {
  Mesh mesh = MakeCube(1.0);
  mesh.indices.push_back(1000);
  mesh.indices.push_back(0);
  mesh.indices.push_back(1);
  EXPECT_EQ(ErrorField(ValidateMesh(mesh)), "mesh.indices");
  mesh = MakeCube(1.0);
  mesh.colors.pop_back();
  EXPECT_EQ(ErrorField(ValidateMesh(mesh)), "mesh.colors");
  mesh = MakeCube(1.0);
  mesh.positions[3].x() = NAN;
  EXPECT_EQ(ErrorField(ValidateMesh(mesh)), "mesh.positions");
  MeshLimits limits;
  limits.max_triangles = 11;
  EXPECT_THAT(std::string(ValidateMesh(MakeCube(1.0), limits).message()), HasSubstr("above limits.max_triangles 11"));
}

}  // namespace
}  // namespace marrt
