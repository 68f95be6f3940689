# Compiler flags for every lisar target, through one INTERFACE target.
add_library(lisar_flags INTERFACE)
add_library(lisar::flags ALIAS lisar_flags)
target_compile_options(lisar_flags INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow=local -Wno-unused-parameter>)
if(LISAR_SANITIZE)
  target_compile_options(lisar_flags INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                               -fno-sanitize-recover=undefined)
  target_link_options(lisar_flags INTERFACE -fsanitize=address,undefined)
endif()
