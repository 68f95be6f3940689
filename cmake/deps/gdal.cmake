# GDAL (GeoTIFF, OGR vectors) and PROJ through GDAL's OGRSpatialReference.
find_package(GDAL CONFIG QUIET)
if(NOT TARGET GDAL::GDAL)
  find_package(GDAL REQUIRED)
endif()
add_library(lisar_dep_gdal INTERFACE)
target_link_libraries(lisar_dep_gdal INTERFACE GDAL::GDAL)
add_library(lisar_dep::gdal ALIAS lisar_dep_gdal)
