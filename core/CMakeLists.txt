# core: errors, rasters (GeoTIFF/EXR), CRS and local frames, atomic output, progress, strict JSON.
lisar_module(core DEPS lisar_dep::json PRIVATE_DEPS lisar_dep::gdal lisar_dep::geographiclib
             lisar_dep::openexr)
