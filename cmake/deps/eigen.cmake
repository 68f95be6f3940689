find_package(Eigen3 REQUIRED NO_MODULE)
add_library(lisar_dep_eigen INTERFACE)
target_link_libraries(lisar_dep_eigen INTERFACE Eigen3::Eigen)
add_library(lisar_dep::eigen ALIAS lisar_dep_eigen)
