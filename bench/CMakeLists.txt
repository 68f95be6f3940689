# Benchmarks (not tests): each bench_<name>.cpp is one executable printing a table.
# Run them all with bench/run.sh.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE lisar::flags lisar::core lisar::lidar lisar::mesh
                                        lisar::roughness lisar::simulate lisar::pipeline)
endforeach()
