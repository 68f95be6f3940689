# CGAL is header-only on Debian 12 (5.5); it needs GMP/MPFR for exact kernels.
find_package(CGAL REQUIRED)
add_library(lisar_dep_cgal INTERFACE)
target_link_libraries(lisar_dep_cgal INTERFACE CGAL::CGAL)
add_library(lisar_dep::cgal ALIAS lisar_dep_cgal)
