# lisar_module(NAME DEPS ...): a library lisar_<name> (alias lisar::<name>) from <name>/src/*.cpp
# with public headers in <name>/include. Sources are globbed so each module's files are its own.
function(lisar_module name)
  cmake_parse_arguments(ARG "" "" "DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB_RECURSE sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
  if(sources)
    add_library(lisar_${name} STATIC ${sources})
    target_include_directories(lisar_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(lisar_${name} PUBLIC lisar::flags ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  else()
    # A module with no content yet stays an empty target.
    add_library(lisar_${name} INTERFACE)
    target_include_directories(lisar_${name} INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/include)
    target_link_libraries(lisar_${name} INTERFACE lisar::flags ${ARG_DEPS})
  endif()
  add_library(lisar::${name} ALIAS lisar_${name})
endfunction()

# lisar_test_suite(NAME DEPS ...): one GoogleTest executable per module from tests/<name>/*.cpp.
function(lisar_test_suite name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  if(NOT sources)
    return()
  endif()
  add_executable(test_${name} ${sources})
  target_link_libraries(test_${name} PRIVATE lisar::flags ${ARG_DEPS} lisar_dep::gtest)
  target_include_directories(test_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_compile_definitions(test_${name} PRIVATE
    LISAR_BINARY="$<TARGET_FILE:lisar>" LISAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(name STREQUAL "e2e")
    add_dependencies(test_${name} lisar)  # end-to-end tests run the built binary
  endif()
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()
