#pragma once
// Closing a GDAL dataset opened for writing is where GDAL writes (the last tiles, the TIFF
// directory, a GeoJSON's features): its failure must not pass silently.
#include <gdal.h>

#include <filesystem>

namespace lisar {

// GDALClose, then throws lisar::Error "<path>: write failed: <GDAL's message>" when it failed.
void closeGdalDataset(GDALDatasetH dataset, const std::filesystem::path& path);

// Vector drivers (GeoJSON) ignore failed writes: the file `written` (the temporary of `path`) is
// read back and must hold one layer of `features` features, else lisar::Error naming `path`.
void checkVectorFile(const std::filesystem::path& written, const std::filesystem::path& path,
                     long long features);

}  // namespace lisar
