# libFuzzer targets (configure with CC=clang CXX=clang++ -DLISAR_FUZZ=ON).
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE lisar::lidar lisar::core)
endforeach()
# The scene/sensor JSON target validates through the pipeline; the PLY target reads meshes too.
target_link_libraries(fuzz_scene_json PRIVATE lisar::pipeline lisar::simulate)
target_link_libraries(fuzz_pcl_readers PRIVATE lisar::mesh)
# Instrument the lidar library too (not only the fuzz entry points), so libFuzzer sees the LAS
# reader's coverage; consumers get the matching runtime through the INTERFACE link options.
# In a fuzz build tree, build the fuzz_* targets (configure with -DLISAR_BUILD_BENCH=OFF).
if(TARGET lisar_lidar)
  target_compile_options(lisar_lidar PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  target_link_options(lisar_lidar INTERFACE -fsanitize=fuzzer-no-link,address,undefined)
endif()
