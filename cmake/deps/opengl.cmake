# Headless OpenGL through EGL (Mesa llvmpipe without a GPU, the vendor's libEGL with one).
find_package(OpenGL REQUIRED COMPONENTS OpenGL EGL)
add_library(lisar_dep_opengl INTERFACE)
target_link_libraries(lisar_dep_opengl INTERFACE OpenGL::OpenGL OpenGL::EGL)
add_library(lisar_dep::opengl ALIAS lisar_dep_opengl)
