# GeographicLib: Debian ships a pkg-config file and a Find module, no CMake config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(GEOGRAPHICLIB REQUIRED IMPORTED_TARGET geographiclib)
add_library(lisar_dep_geographiclib INTERFACE)
target_link_libraries(lisar_dep_geographiclib INTERFACE PkgConfig::GEOGRAPHICLIB)
add_library(lisar_dep::geographiclib ALIAS lisar_dep_geographiclib)
