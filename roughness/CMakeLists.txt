# roughness: regions, per-region statistics, band criteria, roughness -> material.
lisar_module(roughness DEPS lisar::lidar lisar::core PRIVATE_DEPS lisar_dep::gdal lisar_dep::eigen)
