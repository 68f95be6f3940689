# lidar: point-cloud I/O (LAS, PCD, PLY), CRS, ground filtering, DTM rasters, normalization.
lisar_module(lidar DEPS lisar::mesh lisar::core PRIVATE_DEPS lisar_dep::pcl lisar_dep::cgal lisar_dep::gdal
             lisar_dep::eigen)
