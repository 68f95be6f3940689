#include <gtest/gtest.h>

#include "lisar/core/error.hpp"
#include "lisar/lidar/dsm.hpp"
#include "lisar/lidar/dtm.hpp"

namespace lisar {
namespace {

TEST(Dsm, HighestFirstReturnPerCellAndTinFilledGaps) {
  PointCloud cloud;
  // A 10 m x 10 m plane at z = 100 sampled every 0.5 m, with a 3 x 3 m block at z = 110 and a
  // last return under it that must not count.
  for (double x = 0.25; x < 10; x += 0.5)
    for (double y = 0.25; y < 10; y += 0.5) {
      const bool roof = x > 3 && x < 6 && y > 3 && y < 6;
      cloud.x.push_back(x);
      cloud.y.push_back(y);
      cloud.z.push_back(roof ? 110.0 : 100.0);
      cloud.returnNumber.push_back(1);
      cloud.numberOfReturns.push_back(roof ? 2 : 1);
      if (roof) {
        cloud.x.push_back(x);
        cloud.y.push_back(y);
        cloud.z.push_back(100.0);
        cloud.returnNumber.push_back(2);
        cloud.numberOfReturns.push_back(2);
      }
    }
  // Remove the points of one cell so it must be filled: (7..8, 7..8).
  PointCloud thinned;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.x[i] > 7 && cloud.x[i] < 8 && cloud.y[i] > 7 && cloud.y[i] < 8) continue;
    thinned.x.push_back(cloud.x[i]);
    thinned.y.push_back(cloud.y[i]);
    thinned.z.push_back(cloud.z[i]);
    thinned.returnNumber.push_back(cloud.returnNumber[i]);
    thinned.numberOfReturns.push_back(cloud.numberOfReturns[i]);
  }
  const RasterF dsm = buildDsm(thinned, {});
  ASSERT_EQ(dsm.cols, 10);
  ASSERT_EQ(dsm.rows, 10);
  auto at = [&](double x, double y) {
    return dsm.at(int(dsm.transform.colOf(x)), int(dsm.transform.rowOf(y)));
  };
  EXPECT_FLOAT_EQ(at(4.5, 4.5), 110.0f);
  EXPECT_FLOAT_EQ(at(1.5, 1.5), 100.0f);
  EXPECT_FLOAT_EQ(at(7.5, 7.5), 100.0f);  // filled from its plane neighbours
  EXPECT_THROW(buildDsm(PointCloud{}, {}), Error);
}

}  // namespace
}  // namespace lisar
