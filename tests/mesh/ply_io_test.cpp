// PLY round trips (binary and ASCII, double UTM coordinates, face attributes, CRS) and the
// reader's handling of foreign files: big endian, float vertices, polygons, bad input.
#include "lisar/mesh/ply_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "lisar/core/error.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

TriangleMesh utmSquare() {
  TriangleMesh mesh;
  // UTM-size coordinates with sub-millimetre parts: float32 would lose them.
  mesh.vertices = {{513000.123456789, 5403000.987654321, 250.5},
                   {513010.000000001, 5403000.5, 251.25},
                   {513010.25, 5403010.75, 252.0},
                   {513000.5, 5403010.125, 249.875}};
  mesh.faces = {{0, 1, 2}, {0, 2, 3}};
  mesh.material = {3, -1};
  mesh.roughness = {0.25f, 0.125f};
  mesh.dominant = {0.0f, 0.75f};
  mesh.crsWkt = "PROJCS[\"WGS 84 / UTM zone 32N\",\n GEOGCS[\"WGS 84\"]]";
  return mesh;
}

void expectSame(const TriangleMesh& a, const TriangleMesh& b) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  for (std::size_t i = 0; i < a.vertices.size(); ++i)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.vertices[i][k], b.vertices[i][k]) << i;
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.material, b.material);
  EXPECT_EQ(a.roughness, b.roughness);
  EXPECT_EQ(a.dominant, b.dominant);
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

std::string errorOf(const std::filesystem::path& path) {
  try {
    readPly(path);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

TEST(PlyIo, BinaryRoundTripKeepsDoublesAttributesAndCrs) {
  test::TempDir dir;
  const TriangleMesh mesh = utmSquare();
  writePly(dir / "m.ply", mesh);
  const TriangleMesh back = readPly(dir / "m.ply");
  expectSame(mesh, back);
  // The WKT is kept on one header line.
  EXPECT_EQ(back.crsWkt, "PROJCS[\"WGS 84 / UTM zone 32N\",  GEOGCS[\"WGS 84\"]]");
  // Exact size: header + 4 vertices * 24 bytes + 2 faces * (1 + 12 + 4 + 4 + 4) bytes.
  std::ifstream in(dir / "m.ply", std::ios::binary | std::ios::ate);
  const auto size = static_cast<std::size_t>(in.tellg());
  in.seekg(0);
  std::string all(size, '\0');
  in.read(all.data(), static_cast<std::streamsize>(size));
  const std::size_t header = all.find("end_header\n") + 11;
  EXPECT_EQ(size - header, 4u * 24 + 2u * 25);
}

TEST(PlyIo, AsciiRoundTripIsExact) {
  test::TempDir dir;
  const TriangleMesh mesh = utmSquare();
  writePly(dir / "m.ply", mesh, PlyEncoding::Ascii);
  expectSame(mesh, readPly(dir / "m.ply"));
}

TEST(PlyIo, MeshWithoutAttributesAndEmptyMesh) {
  test::TempDir dir;
  TriangleMesh mesh;
  mesh.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh.faces = {{0, 1, 2}};
  writePly(dir / "a.ply", mesh);
  const TriangleMesh back = readPly(dir / "a.ply");
  expectSame(mesh, back);
  EXPECT_TRUE(back.material.empty());
  EXPECT_TRUE(back.crsWkt.empty());
  writePly(dir / "empty.ply", TriangleMesh{});
  const TriangleMesh empty = readPly(dir / "empty.ply");
  EXPECT_EQ(empty.vertexCount(), 0u);
  EXPECT_EQ(empty.faceCount(), 0u);
}

TEST(PlyIo, ReadsAsciiQuadsAsFansWithExtraElementsAndProperties) {
  test::TempDir dir;
  writeText(dir / "q.ply",
            "ply\r\nformat ascii 1.0\r\ncomment from elsewhere\r\n"
            "element vertex 5\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
            "property uchar red\r\n"
            "element face 1\r\nproperty list uchar uint vertex_index\r\nproperty int material\r\n"
            "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
            "end_header\r\n"
            "0 0 0 255\n1 0 0 0\n1 1 0 0\n0 1 0 0\n0.5 2 1.5 7\n"
            "5 0 1 2 4 3 2\n"
            "0 1\n");
  const TriangleMesh mesh = readPly(dir / "q.ply");
  ASSERT_EQ(mesh.vertexCount(), 5u);
  EXPECT_EQ(mesh.vertices[4][1], 2.0);
  EXPECT_EQ(mesh.vertices[4][2], 1.5);
  ASSERT_EQ(mesh.faceCount(), 3u);
  EXPECT_EQ(mesh.faces[0], (std::array<std::uint32_t, 3>{0, 1, 2}));
  EXPECT_EQ(mesh.faces[1], (std::array<std::uint32_t, 3>{0, 2, 4}));
  EXPECT_EQ(mesh.faces[2], (std::array<std::uint32_t, 3>{0, 4, 3}));
  EXPECT_EQ(mesh.material, (std::vector<std::int32_t>{2, 2, 2}));
}

TEST(PlyIo, ReadsBigEndianFloatVerticesAndShortIndices) {
  test::TempDir dir;
  std::string body;
  auto be = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) body.push_back(static_cast<char>(b[n - 1 - i]));
  };
  const float coords[9] = {1.5f, -2.25f, 3.0f, 4.0f, 5.0f, 6.0f, -7.0f, 8.0f, 9.5f};
  for (float c : coords) be(&c, 4);
  body.push_back(3);
  for (std::int16_t i : {std::int16_t(2), std::int16_t(1), std::int16_t(0)}) be(&i, 2);
  const double rough = 0.5;
  be(&rough, 8);
  writeText(dir / "b.ply",
            "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\n"
            "property float y\nproperty float z\nelement face 1\n"
            "property list uchar short vertex_indices\nproperty double roughness\nend_header\n" +
                body);
  const TriangleMesh mesh = readPly(dir / "b.ply");
  ASSERT_EQ(mesh.vertexCount(), 3u);
  EXPECT_EQ(mesh.vertices[0][1], -2.25);
  EXPECT_EQ(mesh.vertices[2][2], 9.5);
  EXPECT_EQ(mesh.faces[0], (std::array<std::uint32_t, 3>{2, 1, 0}));
  EXPECT_EQ(mesh.roughness, (std::vector<float>{0.5f}));
}

const char* kHeader3 =
    "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n"
    "property double z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";

TEST(PlyIo, BadInputIsAnErrorNamingFileAndElement) {
  test::TempDir dir;
  const auto p = dir / "bad.ply";
  const std::string name = p.string();

  writeText(p, "solid stl\n");
  EXPECT_EQ(errorOf(p), name + ": not a PLY file (missing 'ply' magic)");

  writeText(p, std::string(kHeader3) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n");
  EXPECT_EQ(errorOf(p), name + ": face 0: vertex index 3 out of range (3 vertices)");

  writeText(p, std::string(kHeader3) + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(errorOf(p), name + ": vertex 1: coordinate is not finite");

  writeText(p, std::string(kHeader3) + "0 0 0\n1 0 0\n0 1 0\n2 0 1\n");
  EXPECT_EQ(errorOf(p), name + ": face 0: polygon has 2 vertices (need at least 3)");

  writeText(p, std::string(kHeader3) + "0 0 0\n1 0 0\n");
  EXPECT_EQ(errorOf(p), name + ": vertex 2: unexpected end of file");

  writeText(p, std::string(kHeader3) + "0 0 0\n1 x 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(errorOf(p), name + ": vertex 1: 'x' is not a number");

  writeText(p, "ply\nformat ascii 1.0\nelement vertex 1\nproperty double x\nend_header\n0\n");
  EXPECT_EQ(errorOf(p), name + ": vertex element lacks an x, y or z property");

  writeText(p, "ply\nformat ascii 1.0\nelement vertex 0\nproperty quad x\nend_header\n");
  EXPECT_EQ(errorOf(p), name + ": header line 4: unknown type 'quad'");

  writeText(p, "ply\nformat ascii 1.0\nelement vertex 0\n");
  EXPECT_EQ(errorOf(p), name + ": header has no end_header");

  // Truncated binary body.
  writeText(p,
            "ply\nformat binary_little_endian 1.0\nelement vertex 2\nproperty double x\n"
            "property double y\nproperty double z\nend_header\n" +
                std::string(30, '\0'));
  EXPECT_EQ(errorOf(p), name + ": vertex 1: unexpected end of file");

  EXPECT_EQ(errorOf(dir / "missing.ply"), (dir / "missing.ply").string() + ": cannot open");
}

TEST(PlyIo, WriterRejectsInconsistentMeshWithoutLeavingAFile) {
  test::TempDir dir;
  TriangleMesh mesh = utmSquare();
  mesh.material.pop_back();
  const auto p = dir / "w.ply";
  try {
    writePly(p, mesh);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              p.string() + ": face attribute 'material' has 1 values for 2 faces");
  }
  EXPECT_FALSE(std::filesystem::exists(p));
  mesh = utmSquare();
  mesh.faces[1][2] = 9;
  EXPECT_THROW(writePly(p, mesh), Error);
  EXPECT_FALSE(std::filesystem::exists(p));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(PlyIo, GroundZVertexPropertyRoundTripsAndAppends) {
  test::TempDir dir;
  TriangleMesh mesh = utmSquare();
  mesh.groundZ = {250.25, 251.0, std::numeric_limits<double>::quiet_NaN(), 249.5};
  for (PlyEncoding encoding : {PlyEncoding::Binary, PlyEncoding::Ascii}) {
    writePly(dir / "g.ply", mesh, encoding);
    const TriangleMesh back = readPly(dir / "g.ply");
    expectSame(mesh, back);
    ASSERT_EQ(back.groundZ.size(), 4u);
    EXPECT_EQ(back.groundZ[0], 250.25);
    EXPECT_EQ(back.groundZ[1], 251.0);
    EXPECT_TRUE(std::isnan(back.groundZ[2]));  // unknown stays unknown
    EXPECT_EQ(back.groundZ[3], 249.5);
  }
  // Binary: the property in the header, 8 more bytes per vertex; absent, nothing is read.
  writePly(dir / "with.ply", mesh);
  writePly(dir / "without.ply", utmSquare());
  EXPECT_EQ(std::filesystem::file_size(dir / "with.ply") -
                std::filesystem::file_size(dir / "without.ply"),
            std::string("property double ground_z\n").size() + 4 * 8);
  EXPECT_TRUE(readPly(dir / "without.ply").groundZ.empty());
  // A wrong count is refused, naming the file.
  TriangleMesh bad = utmSquare();
  bad.groundZ = {1.0};
  try {
    writePly(dir / "bad.ply", bad);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(
        std::string(e.what()),
        (dir / "bad.ply").string() + ": vertex attribute 'ground_z' has 1 values for 4 vertices");
  }
  // Append: vertices of a side without ground_z get NaN (unknown).
  TriangleMesh merged = utmSquare();
  merged.append(mesh);
  merged.append(utmSquare());
  ASSERT_EQ(merged.groundZ.size(), 12u);
  EXPECT_TRUE(std::isnan(merged.groundZ[0]) && std::isnan(merged.groundZ[3]));
  EXPECT_EQ(merged.groundZ[4], 250.25);
  EXPECT_EQ(merged.groundZ[7], 249.5);
  EXPECT_TRUE(std::isnan(merged.groundZ[11]));
  TriangleMesh plain = utmSquare();
  plain.append(utmSquare());
  EXPECT_TRUE(plain.groundZ.empty());
}

}  // namespace
}  // namespace lisar
