#pragma once
// A georeferenced raster: row-major values, GDAL's affine geotransform, the CRS as WKT.
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lisar {

// GDAL order: x = t[0] + col*t[1] + row*t[2];  y = t[3] + col*t[4] + row*t[5]  (pixel corner).
struct GeoTransform {
  std::array<double, 6> t{0.0, 1.0, 0.0, 0.0, 0.0, -1.0};

  static GeoTransform northUp(double originX, double originY, double cellSize) {
    return {{originX, cellSize, 0.0, originY, 0.0, -cellSize}};
  }
  double cellWidth() const { return t[1]; }
  double cellHeight() const { return -t[5]; }
  // World coordinates of a fractional pixel position (col+0.5,row+0.5 is a cell centre).
  double worldX(double col, double row) const { return t[0] + col * t[1] + row * t[2]; }
  double worldY(double col, double row) const { return t[3] + col * t[4] + row * t[5]; }
  // Fractional pixel position of a world point (north-up transforms only).
  double colOf(double x) const { return (x - t[0]) / t[1]; }
  double rowOf(double y) const { return (y - t[3]) / t[5]; }
};

template <class T>
struct Raster {
  int cols = 0;
  int rows = 0;
  std::vector<T> values;
  GeoTransform transform;
  std::string crsWkt;  // empty: no CRS
  std::optional<double> nodata;

  Raster() = default;
  Raster(int c, int r, T fill = T{}) : cols(c), rows(r), values(std::size_t(c) * r, fill) {}
  T& at(int col, int row) { return values[std::size_t(row) * cols + col]; }
  const T& at(int col, int row) const { return values[std::size_t(row) * cols + col]; }
  bool inside(int col, int row) const { return col >= 0 && row >= 0 && col < cols && row < rows; }
  bool isNodata(T v) const {
    if constexpr (std::is_floating_point_v<T>) {
      if (std::isnan(v)) return true;
    }
    return nodata && static_cast<double>(v) == *nodata;
  }
};

using RasterF = Raster<float>;

// Bilinear interpolation between cell centres of a float raster at world (x, y); nullopt when
// any of the four neighbours is nodata or the point is outside the cell-centre hull (a point in
// the outer half cell uses the edge cells, clamped).
std::optional<double> sampleBilinear(const RasterF& raster, double x, double y);

// GeoTIFF output (tiled, deflate), written to a temporary file and renamed. Band names become
// band descriptions. Supported T: float, double, int32_t, uint8_t, uint16_t.
template <class T>
void writeGeoTiff(const std::filesystem::path& path, const std::vector<const Raster<T>*>& bands,
                  const std::vector<std::string>& bandNames = {});
template <class T>
void writeGeoTiff(const std::filesystem::path& path, const Raster<T>& raster) {
  writeGeoTiff<T>(path, std::vector<const Raster<T>*>{&raster});
}

// Reads band `band` (1-based) of any GDAL raster (GeoTIFF, PNG, EXR...) as float32. Without
// readCrs crsWkt stays empty: turning GeoTIFF keys into WKT costs ~5 ms a file (PROJ), more than
// reading a small raster (the quicklooks need no CRS).
RasterF readRasterF(const std::filesystem::path& path, int band = 1, bool readCrs = true);

// Multi-layer float32 OpenEXR (one channel per layer, all of one size), written atomically.
struct ExrLayer {
  std::string name;
  const float* data;  // rows*cols values, row-major
};
void writeExr(const std::filesystem::path& path, int cols, int rows,
              const std::vector<ExrLayer>& layers);
// Reads every channel of a float EXR: names and row-major data.
struct ExrImage {
  int cols = 0, rows = 0;
  std::vector<std::string> names;
  std::vector<std::vector<float>> channels;
  const std::vector<float>& channel(const std::string& name) const;
};
ExrImage readExr(const std::filesystem::path& path);

}  // namespace lisar
