# Intel Embree 3 (Debian libembree-dev 3.13): BVH build and ray traversal of the traced bounces.
find_package(embree 3.0 REQUIRED CONFIG)
add_library(lisar_dep_embree INTERFACE)
target_link_libraries(lisar_dep_embree INTERFACE embree)
add_library(lisar_dep::embree ALIAS lisar_dep_embree)
