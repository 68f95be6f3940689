# mesh: height-threshold triangulation, the mesh type with per-face attributes, PLY/OBJ/CityJSON.
lisar_module(mesh DEPS lisar::core PRIVATE_DEPS lisar_dep::cgal lisar_dep::gdal lisar_dep::json)
