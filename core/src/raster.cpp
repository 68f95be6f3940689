#include "lisar/core/raster.hpp"

#include <gdal_priv.h>

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <algorithm>
#include <cstring>
#include <mutex>

#include "lisar/core/atomic_file.hpp"
#include "lisar/core/error.hpp"
#include "lisar/core/gdal_close.hpp"

namespace lisar {

namespace {

void registerGdal() {
  static std::once_flag once;
  std::call_once(once, [] {
    GDALAllRegister();
    CPLSetErrorHandler(CPLQuietErrorHandler);  // errors are reported through our exceptions
  });
}

template <class T>
GDALDataType gdalType();
template <>
GDALDataType gdalType<float>() { return GDT_Float32; }
template <>
GDALDataType gdalType<double>() { return GDT_Float64; }
template <>
GDALDataType gdalType<std::int32_t>() { return GDT_Int32; }
template <>
GDALDataType gdalType<std::uint8_t>() { return GDT_Byte; }
template <>
GDALDataType gdalType<std::uint16_t>() { return GDT_UInt16; }

}  // namespace

std::optional<double> sampleBilinear(const RasterF& raster, double x, double y) {
  if (raster.cols == 0 || raster.rows == 0) return std::nullopt;
  // Position relative to cell centres.
  double fc = raster.transform.colOf(x) - 0.5;
  double fr = raster.transform.rowOf(y) - 0.5;
  if (!(fc >= -0.5 && fr >= -0.5 && fc <= raster.cols - 0.5 && fr <= raster.rows - 0.5))
    return std::nullopt;
  fc = std::clamp(fc, 0.0, double(raster.cols - 1));
  fr = std::clamp(fr, 0.0, double(raster.rows - 1));
  const int c0 = std::min(int(fc), raster.cols - 1), r0 = std::min(int(fr), raster.rows - 1);
  const int c1 = std::min(c0 + 1, raster.cols - 1), r1 = std::min(r0 + 1, raster.rows - 1);
  const double wc = fc - c0, wr = fr - r0;
  const float v00 = raster.at(c0, r0), v10 = raster.at(c1, r0);
  const float v01 = raster.at(c0, r1), v11 = raster.at(c1, r1);
  if (raster.isNodata(v00) || raster.isNodata(v10) || raster.isNodata(v01) ||
      raster.isNodata(v11))
    return std::nullopt;
  return (1 - wr) * ((1 - wc) * v00 + wc * v10) + wr * ((1 - wc) * v01 + wc * v11);
}

template <class T>
void writeGeoTiff(const std::filesystem::path& path, const std::vector<const Raster<T>*>& bands,
                  const std::vector<std::string>& bandNames) {
  registerGdal();
  LISAR_CHECK(!bands.empty());
  const Raster<T>& first = *bands.front();
  if (first.cols <= 0 || first.rows <= 0)
    throw Error(concat(path.string(), ": cannot write an empty raster"));
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  if (!driver) throw Error("GDAL has no GTiff driver");
  AtomicOutput out(path);
  char** options = nullptr;
  options = CSLSetNameValue(options, "COMPRESS", "DEFLATE");
  options = CSLSetNameValue(options, "TILED", "YES");
  if (bands.size() > 1) options = CSLSetNameValue(options, "INTERLEAVE", "BAND");
  GDALDataset* ds = driver->Create(out.tempPath().c_str(), first.cols, first.rows,
                                   int(bands.size()), gdalType<T>(), options);
  CSLDestroy(options);
  if (!ds) throw Error(concat(path.string(), ": cannot create GeoTIFF: ", CPLGetLastErrorMsg()));
  double gt[6];
  std::copy(first.transform.t.begin(), first.transform.t.end(), gt);
  ds->SetGeoTransform(gt);
  if (!first.crsWkt.empty()) ds->SetProjection(first.crsWkt.c_str());
  CPLErr err = CE_None;
  for (std::size_t b = 0; b < bands.size(); ++b) {
    const Raster<T>& band = *bands[b];
    LISAR_CHECK(band.cols == first.cols && band.rows == first.rows);
    GDALRasterBand* rb = ds->GetRasterBand(int(b) + 1);
    if (band.nodata) rb->SetNoDataValue(*band.nodata);
    if (b < bandNames.size()) rb->SetDescription(bandNames[b].c_str());
    err = std::max(err, rb->RasterIO(GF_Write, 0, 0, band.cols, band.rows,
                                     const_cast<T*>(band.values.data()), band.cols, band.rows,
                                     gdalType<T>(), 0, 0));
  }
  if (err != CE_None) {
    const std::string why = CPLGetLastErrorMsg();
    GDALClose(ds);
    throw Error(concat(path.string(), ": write failed: ", why));
  }
  closeGdalDataset(ds, path);  // GDAL writes the compressed tiles here
  out.commit();
}

template void writeGeoTiff<float>(const std::filesystem::path&, const std::vector<const Raster<float>*>&, const std::vector<std::string>&);
template void writeGeoTiff<double>(const std::filesystem::path&, const std::vector<const Raster<double>*>&, const std::vector<std::string>&);
template void writeGeoTiff<std::int32_t>(const std::filesystem::path&, const std::vector<const Raster<std::int32_t>*>&, const std::vector<std::string>&);
template void writeGeoTiff<std::uint8_t>(const std::filesystem::path&, const std::vector<const Raster<std::uint8_t>*>&, const std::vector<std::string>&);
template void writeGeoTiff<std::uint16_t>(const std::filesystem::path&, const std::vector<const Raster<std::uint16_t>*>&, const std::vector<std::string>&);

RasterF readRasterF(const std::filesystem::path& path, int band, bool readCrs) {
  registerGdal();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!ds) throw Error(concat(path.string(), ": cannot open raster: ", CPLGetLastErrorMsg()));
  struct Closer {
    GDALDataset* d;
    ~Closer() { GDALClose(d); }
  } closer{ds};
  if (band < 1 || band > ds->GetRasterCount())
    throw Error(concat(path.string(), ": has no band ", band));
  RasterF raster(ds->GetRasterXSize(), ds->GetRasterYSize());
  double gt[6];
  if (ds->GetGeoTransform(gt) == CE_None) std::copy(gt, gt + 6, raster.transform.t.begin());
  if (const char* wkt = readCrs ? ds->GetProjectionRef() : nullptr; wkt && *wkt)
    raster.crsWkt = wkt;
  GDALRasterBand* rb = ds->GetRasterBand(band);
  int hasNodata = 0;
  const double nodata = rb->GetNoDataValue(&hasNodata);
  if (hasNodata) raster.nodata = nodata;
  if (rb->RasterIO(GF_Read, 0, 0, raster.cols, raster.rows, raster.values.data(), raster.cols,
                   raster.rows, GDT_Float32, 0, 0) != CE_None)
    throw Error(concat(path.string(), ": read failed: ", CPLGetLastErrorMsg()));
  return raster;
}

void writeExr(const std::filesystem::path& path, int cols, int rows,
              const std::vector<ExrLayer>& layers) {
  if (cols <= 0 || rows <= 0) throw Error(concat(path.string(), ": cannot write an empty image"));
  AtomicOutput out(path);
  try {
    Imf::Header header(cols, rows);
    header.compression() = Imf::ZIP_COMPRESSION;
    Imf::FrameBuffer frame;
    for (const auto& layer : layers) {
      header.channels().insert(layer.name, Imf::Channel(Imf::FLOAT));
      frame.insert(layer.name, Imf::Slice(Imf::FLOAT, (char*)layer.data, sizeof(float),
                                          sizeof(float) * std::size_t(cols)));
    }
    {
      Imf::OutputFile file(out.tempPath().c_str(), header);
      file.setFrameBuffer(frame);
      file.writePixels(rows);
    }
    // OutputFile's destructor writes the line offsets and swallows a failure: read them back.
    if (!Imf::InputFile(out.tempPath().c_str()).isComplete())
      throw Error("the file is incomplete (disk full?)");
  } catch (const std::exception& e) {
    throw Error(concat(path.string(), ": cannot write EXR: ", e.what()));
  }
  out.commit();
}

const std::vector<float>& ExrImage::channel(const std::string& name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return channels[i];
  throw Error(concat("EXR image has no channel '", name, "'"));
}

ExrImage readExr(const std::filesystem::path& path) {
  ExrImage image;
  try {
    Imf::InputFile file(path.c_str());
    const Imath::Box2i dw = file.header().dataWindow();
    image.cols = dw.max.x - dw.min.x + 1;
    image.rows = dw.max.y - dw.min.y + 1;
    Imf::FrameBuffer frame;
    const auto& channelList = file.header().channels();
    for (auto it = channelList.begin(); it != channelList.end(); ++it) image.names.push_back(it.name());
    image.channels.resize(image.names.size());
    for (std::size_t i = 0; i < image.names.size(); ++i) {
      image.channels[i].resize(std::size_t(image.cols) * image.rows);
      char* base = reinterpret_cast<char*>(image.channels[i].data()) -
                   (std::ptrdiff_t(dw.min.x) + std::ptrdiff_t(dw.min.y) * image.cols) * sizeof(float);
      frame.insert(image.names[i], Imf::Slice(Imf::FLOAT, base, sizeof(float),
                                              sizeof(float) * std::size_t(image.cols)));
    }
    file.setFrameBuffer(frame);
    file.readPixels(dw.min.y, dw.max.y);
  } catch (const std::exception& e) {
    throw Error(concat(path.string(), ": cannot read EXR: ", e.what()));
  }
  return image;
}

}  // namespace lisar
