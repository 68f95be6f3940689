find_package(nlohmann_json 3.10 REQUIRED)
add_library(lisar_dep_json INTERFACE)
target_link_libraries(lisar_dep_json INTERFACE nlohmann_json::nlohmann_json)
add_library(lisar_dep::json ALIAS lisar_dep_json)
