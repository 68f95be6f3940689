// TIN hole filling on a CGAL Delaunay triangulation: the only file that includes CGAL's
// triangulation headers. Only the data cells on the border of a hole (or of the raster) are
// triangulated: they include every vertex of the data's convex hull, so the TIN covers exactly
// the hull, and a hole is interpolated from the ring of cells around it.
#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <utility>
#include <vector>

#include "lisar/lidar/dtm.hpp"

namespace lisar {
namespace {
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<float, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using Point = Kernel::Point_2;
}  // namespace

std::size_t fillHolesTin(RasterF& raster) {
  const int cols = raster.cols, rows = raster.rows;
  auto empty = [&](int c, int r) { return raster.isNodata(raster.at(c, r)); };
  std::vector<std::pair<Point, float>> border;
  std::size_t holes = 0;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if (empty(c, r)) {
        ++holes;
        continue;
      }
      bool onBorder = c == 0 || r == 0 || c == cols - 1 || r == rows - 1;
      for (int dr = -1; dr <= 1 && !onBorder; ++dr)
        for (int dc = -1; dc <= 1 && !onBorder; ++dc)
          if (raster.inside(c + dc, r + dr) && empty(c + dc, r + dr)) onBorder = true;
      if (onBorder) border.emplace_back(Point(c, r), raster.at(c, r));
    }
  if (holes == 0 || border.size() < 3) return 0;
  Delaunay tin;
  tin.insert(border.begin(), border.end());  // spatially sorted bulk insertion
  if (tin.dimension() < 2) return 0;
  std::size_t filled = 0;
  Delaunay::Face_handle hint;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if (!empty(c, r)) continue;
      const Point p(c, r);
      Delaunay::Locate_type type;
      int li;
      hint = tin.locate(p, type, li, hint);
      if (type == Delaunay::OUTSIDE_CONVEX_HULL || type == Delaunay::OUTSIDE_AFFINE_HULL) continue;
      // On a hull edge, locate may answer with the infinite face beside it.
      if (type == Delaunay::EDGE && tin.is_infinite(hint)) hint = hint->neighbor(li);
      if (tin.is_infinite(hint)) continue;
      const Point& a = hint->vertex(0)->point();
      const Point& b = hint->vertex(1)->point();
      const Point& d = hint->vertex(2)->point();
      // Barycentric coordinates of p in (a, b, d).
      const double det = (b.y() - d.y()) * (a.x() - d.x()) + (d.x() - b.x()) * (a.y() - d.y());
      const double wa = ((b.y() - d.y()) * (p.x() - d.x()) + (d.x() - b.x()) * (p.y() - d.y())) / det;
      const double wb = ((d.y() - a.y()) * (p.x() - d.x()) + (a.x() - d.x()) * (p.y() - d.y())) / det;
      const double wd = 1.0 - wa - wb;
      raster.at(c, r) = float(wa * hint->vertex(0)->info() + wb * hint->vertex(1)->info() +
                              wd * hint->vertex(2)->info());
      ++filled;
    }
  return filled;
}

}  // namespace lisar
