// The 16k x 16k extreme (opt-in: LISAR_LARGE_TESTS=1; a 1 GiB raster and minutes of CPU): the
// mesher's extra memory stays a small fraction of the raster's, and the bound holds.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdlib>

#include "lisar/mesh/raster_mesh.hpp"
#include "lisar/mesh/synthetic_city.hpp"
#include "test_support.hpp"

namespace lisar {
namespace {

double peakRssBytes() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return double(usage.ru_maxrss) * 1024.0;  // Linux: kilobytes
}

TEST(LargeRaster, SixteenKSquaredWithinBoundedMemory) {
  if (!std::getenv("LISAR_LARGE_TESTS"))
    GTEST_SKIP() << "set LISAR_LARGE_TESTS=1 to mesh a 16384 x 16384 raster";
  SyntheticCityOptions city;
  city.cols = city.rows = 16384;
  city.buildings = 40 * 256;
  const RasterF dsm = syntheticCity(city);
  const double rasterBytes = double(dsm.values.size()) * sizeof(float);
  const double before = peakRssBytes();
  RasterMeshOptions options;
  options.tin.maxError = 1.0;
  RasterMeshReport report;
  const TriangleMesh mesh = meshFromRaster(dsm, options, &report);
  const double grown = peakRssBytes() - before;
  EXPECT_LE(report.maxError, 1.0);
  EXPECT_EQ(report.samples, dsm.values.size());
  // Block fits (1/16 of the raster) + TIN and mesh arrays (~250 bytes per triangle, generous).
  EXPECT_LT(grown, rasterBytes / 8 + 250.0 * double(report.triangles))
      << "grown " << grown / 1e6 << " MB for " << report.triangles << " triangles";
  std::printf("16k: %zu triangles, max error %.4f, %.1f s, peak grew %.0f MB (raster %.0f MB)\n",
              report.triangles, report.maxError, report.seconds, grown / 1e6, rasterBytes / 1e6);
}

}  // namespace
}  // namespace lisar
