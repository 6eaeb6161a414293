find_package(embree 3 REQUIRED)

add_library(untangle_render src/sheet.cpp)
target_include_directories(untangle_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(untangle_render SYSTEM PRIVATE /usr/include/stb)
target_link_libraries(untangle_render PUBLIC untangle_collision untangle_io untangle_core PRIVATE embree untangle_warnings)
