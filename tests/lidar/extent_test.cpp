// The robust extent of the DTM and DSM grids (issue 20, case 3): noise and far outliers do not
// stretch them; the streaming builder gives the extent of the whole cloud.
#include "lisar/lidar/extent.hpp"

#include <gtest/gtest.h>

#include "lisar/core/crs.hpp"

namespace lisar {
namespace {

PointCloud square(double side, double step) {
  PointCloud c;
  for (double x = 0; x <= side; x += step)
    for (double y = 0; y <= side; y += step) {
      c.x.push_back(500000 + x);
      c.y.push_back(5400000 + y);
      c.z.push_back(100);
    }
  c.enableAllAttributes();
  for (auto& k : c.classification) k = 2;
  c.crs = Crs::fromEpsg(32632);
  return c;
}

void add(PointCloud& c, double x, double y, std::uint8_t cls) {
  const std::size_t n = c.size();
  c.resize(n + 1);
  c.x[n] = x, c.y[n] = y, c.z[n] = 100, c.classification[n] = cls;
}

TEST(RobustExtent, NoiseAndFarOutliersDoNotStretchIt) {
  PointCloud c = square(150, 0.5);  // 90601 points
  add(c, 515000, 5415000, 7);       // low noise, 15 km away
  add(c, 500075, 5420000, 18);      // high noise
  add(c, 495000, 5400075, 2);       // a far "ground" point, 5 km west
  add(c, 500200, 5400075, 1);       // 50 m beyond the edge: within the margin, kept
  const RobustExtent e = robustXyExtent(c);
  EXPECT_EQ(e.minX, 500000);
  EXPECT_EQ(e.maxX, 500200);
  EXPECT_EQ(e.minY, 5400000);
  EXPECT_EQ(e.maxY, 5400150);
  EXPECT_EQ(e.noise, 2u);
  EXPECT_EQ(e.outliers, 1u);
  EXPECT_FALSE(e.accepts(495000, 5400075));
}

TEST(RobustExtent, SmallCloudsKeepEveryPointThatIsNotNoise) {
  PointCloud c = square(2, 1);  // 9 points
  add(c, 510000, 5400000, 2);   // 10 km away, but a 10-point cloud cannot tell
  add(c, 520000, 5400000, 7);
  const RobustExtent e = robustXyExtent(c);
  EXPECT_EQ(e.maxX, 510000);
  EXPECT_EQ(e.outliers, 0u);
  EXPECT_EQ(e.noise, 1u);
  PointCloud one = square(0, 1);
  const RobustExtent single = robustXyExtent(one);
  EXPECT_EQ(single.minX, single.maxX);
  EXPECT_EQ(single.minY, single.maxY);
}

TEST(RobustExtent, StreamingInChunksGivesTheWholeCloudsExtent) {
  PointCloud c = square(100, 0.25);  // 160801 points
  add(c, 490000, 5400050, 2);
  add(c, 500050, 5390000, 1);
  const RobustExtent whole = robustXyExtent(c);
  RobustExtentBuilder b(c.size(), 100.0);
  auto chunks = [&](auto&& sink) {
    for (std::size_t start = 0; start < c.size(); start += 7777) {
      PointCloud chunk;
      const std::size_t n = std::min<std::size_t>(7777, c.size() - start);
      chunk.x.assign(c.x.begin() + start, c.x.begin() + start + n);
      chunk.y.assign(c.y.begin() + start, c.y.begin() + start + n);
      chunk.z.assign(c.z.begin() + start, c.z.begin() + start + n);
      chunk.classification.assign(c.classification.begin() + start,
                                  c.classification.begin() + start + n);
      sink(chunk);
    }
  };
  chunks([&](const PointCloud& chunk) { b.add(chunk); });
  b.window();
  ASSERT_TRUE(b.needsBoundsPass());
  chunks([&](const PointCloud& chunk) { b.addBounds(chunk); });
  const RobustExtent& s = b.extent();
  EXPECT_EQ(s.minX, whole.minX);
  EXPECT_EQ(s.maxX, whole.maxX);
  EXPECT_EQ(s.minY, whole.minY);
  EXPECT_EQ(s.maxY, whole.maxY);
  EXPECT_EQ(s.outliers, 2u);
  EXPECT_EQ(whole.outliers, 2u);
}

}  // namespace
}  // namespace lisar
