find_package(embree 3 REQUIRED)
# The sheet makes its Embree device inside a one-thread arena (src/sheet.cpp).
find_package(TBB REQUIRED)

add_library(untangle_render src/sheet.cpp)
target_include_directories(untangle_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(untangle_render SYSTEM PRIVATE /usr/include/stb)
target_link_libraries(untangle_render PUBLIC untangle_collision untangle_io untangle_core PRIVATE embree TBB::tbb untangle_warnings)
