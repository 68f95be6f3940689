find_package(PNG REQUIRED)
add_library(lisar_dep_png INTERFACE)
target_link_libraries(lisar_dep_png INTERFACE PNG::PNG)
add_library(lisar_dep::png ALIAS lisar_dep_png)
