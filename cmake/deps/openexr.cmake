# OpenEXR 3 (Debian 12) ships a CMake config; Imath comes with it.
find_package(OpenEXR REQUIRED CONFIG)
add_library(lisar_dep_openexr INTERFACE)
target_link_libraries(lisar_dep_openexr INTERFACE OpenEXR::OpenEXR)
add_library(lisar_dep::openexr ALIAS lisar_dep_openexr)
