#include "lisar/core/gdal_close.hpp"

#include <gdal_priv.h>
#include <ogrsf_frmts.h>

#include "lisar/core/error.hpp"

namespace lisar {

void closeGdalDataset(GDALDatasetH dataset, const std::filesystem::path& path) {
  // GDAL 3.6's GDALClose returns nothing: a failure (a full disk while the last tiles and the
  // directory are flushed) is only in the thread's last error, reset here first.
  CPLErrorReset();
  GDALClose(dataset);
  if (CPLGetLastErrorType() >= CE_Failure)
    throw Error(concat(path.string(), ": write failed: ", CPLGetLastErrorMsg()));
}

void checkVectorFile(const std::filesystem::path& written, const std::filesystem::path& path,
                     long long features) {
  GDALDataset* ds = static_cast<GDALDataset*>(
      GDALOpenEx(written.c_str(), GDAL_OF_VECTOR | GDAL_OF_READONLY, nullptr, nullptr, nullptr));
  long long found = -1;
  if (ds && ds->GetLayerCount() == 1) found = ds->GetLayer(0)->GetFeatureCount(TRUE);
  if (ds) GDALClose(ds);
  if (found != features)
    throw Error(concat(path.string(), ": write failed: the file reads back ",
                       found < 0 ? std::string("as no vector layer") : concat(found, " features"),
                       " of ", features, " (disk full?)"));
}

}  // namespace lisar
