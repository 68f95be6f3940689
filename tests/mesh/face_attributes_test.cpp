#include <gtest/gtest.h>

#include <cmath>

#include "lisar/mesh/face_attributes.hpp"

namespace lisar {
namespace {

TEST(FaceAttributes, EachFaceTakesTheCellUnderItsCentroid) {
  // Two triangles over a 2 x 1 raster of 10 m cells starting at (100, 210): left cell material 3
  // roughness 0.02, right cell material 1 and nodata roughness.
  TriangleMesh mesh;
  mesh.vertices = {{100, 200, 0}, {110, 200, 0}, {100, 210, 0}, {120, 200, 0}, {120, 210, 0}};
  mesh.faces = {{0, 1, 2}, {1, 3, 4}};
  RasterF material(2, 1), roughness(2, 1);
  material.transform = roughness.transform = GeoTransform::northUp(100, 210, 10);
  material.values = {3, 1};
  roughness.values = {0.02f, -1};
  roughness.nodata = -1;
  FaceAttributeSources s;
  s.material = &material;
  s.roughness = &roughness;
  s.fallbackMaterial = 7;
  s.dominantByMaterial = {0.0, 0.6, 0.3, 0.1};
  assignFaceAttributes(mesh, s);
  ASSERT_EQ(mesh.material.size(), 2u);
  EXPECT_EQ(mesh.material[0], 3);
  EXPECT_EQ(mesh.material[1], 1);
  EXPECT_FLOAT_EQ(mesh.roughness[0], 0.02f);
  EXPECT_TRUE(std::isnan(mesh.roughness[1]));
  EXPECT_FLOAT_EQ(mesh.dominant[0], 0.1f);
  EXPECT_FLOAT_EQ(mesh.dominant[1], 0.6f);
  // A face outside the rasters keeps the fallback material (and 0 dominant beyond the list).
  mesh.vertices.push_back({500, 500, 0});
  mesh.vertices.push_back({510, 500, 0});
  mesh.vertices.push_back({500, 510, 0});
  mesh.faces.push_back({5, 6, 7});
  assignFaceAttributes(mesh, s);
  EXPECT_EQ(mesh.material[2], 7);
  EXPECT_FLOAT_EQ(mesh.dominant[2], 0.0f);
}

}  // namespace
}  // namespace lisar
