find_package(CLI11 REQUIRED CONFIG)
add_library(lisar_dep_cli11 INTERFACE)
target_link_libraries(lisar_dep_cli11 INTERFACE CLI11::CLI11)
add_library(lisar_dep::cli11 ALIAS lisar_dep_cli11)
