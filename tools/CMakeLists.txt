# One `lisar` executable: a thin main and one file per subcommand (cmd_<name>.cpp). Each file
# registers itself with the command registry, so adding a subcommand touches only its own file.
# The pipeline behind `lisar run`: orchestration of the module libraries.
file(GLOB pipeline_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/src/*.cpp)
add_library(lisar_pipeline STATIC ${pipeline_sources})
add_library(lisar::pipeline ALIAS lisar_pipeline)
target_include_directories(lisar_pipeline PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/pipeline/include)
target_link_libraries(lisar_pipeline PUBLIC lisar::flags lisar::core lisar::lidar lisar::mesh
                                            lisar::roughness lisar::simulate lisar::report
                                            lisar_dep::json)
# lisar batch mosaics with GDAL's utilities (GDALBuildVRT, GDALTranslate).
target_link_libraries(lisar_pipeline PRIVATE lisar_dep::gdal)

file(GLOB command_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(lisar main.cpp command_registry.cpp ${command_sources})
target_include_directories(lisar PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(lisar PRIVATE lisar::flags lisar::pipeline lisar::core lisar::lidar lisar::mesh
                                    lisar::roughness lisar::simulate lisar_dep::cli11
                                    lisar_dep::json)
target_compile_definitions(lisar PRIVATE LISAR_VERSION="${PROJECT_VERSION}")
