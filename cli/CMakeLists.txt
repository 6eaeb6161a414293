find_package(CLI11 REQUIRED)

add_executable(untangle main.cpp info.cpp humanoid.cpp)
target_link_libraries(untangle PRIVATE untangle_io untangle_core CLI11::CLI11 untangle_warnings)
target_compile_definitions(untangle PRIVATE UNTANGLE_VERSION="${PROJECT_VERSION}")
