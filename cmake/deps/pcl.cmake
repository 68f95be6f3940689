# PCL: ask only for the components used. PCL's config pulls in VTK whose config wants MPI
# targets, so find MPI first (quietly; VTK only needs the targets to exist).
find_package(MPI QUIET COMPONENTS C)
find_package(PCL 1.12 REQUIRED COMPONENTS common io filters segmentation kdtree search)
add_library(lisar_dep_pcl INTERFACE)
target_include_directories(lisar_dep_pcl SYSTEM INTERFACE ${PCL_INCLUDE_DIRS})
target_link_libraries(lisar_dep_pcl INTERFACE ${PCL_LIBRARIES})
target_compile_definitions(lisar_dep_pcl INTERFACE ${PCL_DEFINITIONS})
add_library(lisar_dep::pcl ALIAS lisar_dep_pcl)
