#pragma once
// Map <-> radar geometry for the plane-wave sensor of DESIGN.md, and geocoding of radar-geometry
// layers onto a map grid in the scene's CRS (terrain-corrected with a DTM, as GEC/EEC products
// are: buildings stay laid over on the map, exactly where a real geocoded image shows them).
#include <array>
#include <optional>
#include <string>
#include <vector>

#include "lisar/core/raster.hpp"
#include "lisar/simulate/orbit.hpp"

namespace lisar {

// The radar grid of a plane-wave image, as metadata.json's `grid` states it: pixel (0, 0) is at
// azimuth a0 = f.P and slant-range offset r0 = -u.P; rows grow with azimuth, columns with range.
struct PlaneWaveGrid {
  double headingDeg = 0, incidenceDeg = 35;
  bool rightLooking = true;
  bool groundRange = false;  // columns in ground range: coordinate -u.P / sin(theta)
  int rows = 0, cols = 0;
  double azimuth0 = 0, range0 = 0, azimuthSpacing = 1, rangeSpacing = 1;

  Vec3d azimuthDirection() const;  // f = (sin psi, cos psi, 0)
  Vec3d lookDirection() const;     // horizontal l, towards the far range
  Vec3d toSensor() const;          // u = -sin(theta) l + cos(theta) z
  // Fractional (row, col) of a point in the mesh's frame (metres).
  std::array<double, 2> radarFromMap(const Vec3d& p) const;
  // The point at height z whose radar position is (row, col): closed form, two linear equations.
  std::array<double, 2> mapFromRadar(double row, double col, double z) const;
};

// Inverse with terrain: the map point on the DTM surface at radar (row, col), by fixed-point
// iteration on the height (converges since |dz/dground| * cot(theta) < 1 on ordinary terrain).
// nullopt when the DTM has no value there or the iteration does not converge.
std::optional<std::array<double, 2>> mapFromRadarOnDtm(const PlaneWaveGrid& grid, double row,
                                                      double col, const RasterF& dtm,
                                                      double zToMetre = 1.0);

// Geocodes layers (row-major rows x cols radar images) onto the DTM's grid: each map cell's centre
// (x, y, DTM(x, y)) is mapped to radar coordinates and sampled (bilinear for `bilinear` layers,
// nearest for masks). Cells outside the radar image or without DTM get nodata (NaN).
struct RadarLayer {
  std::string name;
  const std::vector<float>* values;
  bool bilinear = true;
};
// xyToMetre scales the map grid's coordinates into the radar frame's metres (a map in feet).
std::vector<RasterF> geocodeLayers(const PlaneWaveGrid& grid, const std::vector<RadarLayer>& layers,
                                   const RasterF& dtm, double zToMetre = 1.0,
                                   double xyToMetre = 1.0);

}  // namespace lisar
