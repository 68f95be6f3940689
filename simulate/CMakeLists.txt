# simulate: sensor geometry, materials, the EGL/OpenGL renderer, speckle, outputs.
lisar_module(simulate DEPS lisar::mesh lisar::core PRIVATE_DEPS lisar_dep::opengl lisar_dep::embree
             lisar_dep::openexr lisar_dep::png lisar_dep::geographiclib)
target_compile_definitions(lisar_simulate PRIVATE LISAR_VERSION="${PROJECT_VERSION}")
